"""The benchmark of the muscle examples E1/E2 (:mod:`biooc.bench.examples`)."""

from biooc.bench.examples import bench_examples


def test_bench_entry_point_exists():
    assert callable(bench_examples)
