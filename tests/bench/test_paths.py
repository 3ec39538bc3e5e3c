"""The benchmark of the cylinder wrap against the reference path
(:mod:`biooc.bench.paths`)."""

from __future__ import annotations

from biooc.bench.paths import bench_cylinder_wrap


def test_cylinder_wrap_is_100_times_faster_than_the_reference():
    result = bench_cylinder_wrap(n=20)
    print(f"\ncylinder_wrap {result['numpy_us']:.1f} us, reference {result['reference_us']:.0f} us")
    assert result["speedup"] >= 100
