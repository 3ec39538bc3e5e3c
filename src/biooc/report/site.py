"""``biooc report FILES... -o DIR``: a self-contained static site of result files.

Layout of DIR (every reference is relative, so the site works from a file:// URL and offline)::

    index.html                     every result and every comparison
    <result>.html, <result>/       one page per result and its figures (PNG and SVG)
    compare-<scenario>.html, ...   one page per scenario with two or more results (criteria;
                                   for a muscle example: its integrators, never mixed)
    plotly.min.js                  the one copy of plotly.js (from the plotly package)
    report.js, style.css           the site's script and style
    .biooc-report                  marks the directory as a report (it may be replaced)

The site is built in a temporary directory beside DIR and renamed into place: a failure never
leaves a half-built report, and DIR is replaced only when it is empty or an earlier report.
"""

from __future__ import annotations

import re
import shutil
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from biooc.errors import ResultError
from biooc.examples.data import ExampleData
from biooc.report.data import ResultData, load_result

MARKER = ".biooc-report"
STATIC = ("report.js", "style.css")


@dataclass
class Site:
    """What :func:`build_site` wrote: the directory, the pages and the figure count."""

    directory: Path
    pages: list[Path]
    n_figures: int

    @property
    def index(self) -> Path:
        return self.directory / "index.html"


def plotly_js() -> Path:
    """The offline plotly.js bundled with the plotly Python package.

    Raises
    ------
    ResultError
        If the plotly package (a dependency of biooc) is missing.
    """
    try:
        path = Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))
    except ModuleNotFoundError as exc:
        msg = "the plotly package is not installed; pip install plotly (a biooc dependency)"
        raise ResultError(msg) from exc
    if not path.is_file():
        msg = f"plotly.min.js not found in the plotly package ({path})"
        raise ResultError(msg)
    return path


def slug(text: str, taken: set[str]) -> str:
    """A file-name-safe, unique (within ``taken``) version of ``text``; adds it to taken."""
    base = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._") or "result"
    name, k = base, 2
    while name.lower() in taken or name.lower() in {"index", "plotly.min", "report", "style"}:
        name, k = f"{base}-{k}", k + 1
    taken.add(name.lower())
    return name


def group_key(data: ResultData | ExampleData) -> tuple[str, bool]:
    """The comparison group of a result: its scenario name, and whether it is a muscle
    example (examples compare integrators, the others criteria; never mixed)."""
    return data.name, isinstance(data, ExampleData)


def groups(datas: Sequence[ResultData | ExampleData]) -> dict[tuple[str, bool], list[int]]:
    """Indices of the results of each group (:func:`group_key`) with two or more results."""
    out: dict[tuple[str, bool], list[int]] = {}
    for i, d in enumerate(datas):
        out.setdefault(group_key(d), []).append(i)
    return {k: v for k, v in out.items() if len(v) > 1}


def _check_target(out_dir: Path) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        msg = f"cannot write the report to {out_dir}: it is a file"
        raise ResultError(msg)
    if out_dir.is_dir() and any(out_dir.iterdir()) and not (out_dir / MARKER).exists():
        msg = (
            f"cannot write the report to {out_dir}: the directory is not empty and not an "
            "earlier biooc report; choose another -o"
        )
        raise ResultError(msg)


def _replace(tmp: Path, out_dir: Path) -> None:
    if out_dir.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old.", dir=out_dir.parent))
        out_dir.rename(old / "site")
        tmp.rename(out_dir)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(out_dir)


def _result_page(path: str, directory: str, link: str | None) -> tuple[str, int]:
    """One result's figures (written into ``directory``) and page: (HTML, figure count).
    Runs in a worker process of :func:`build_site` or in the caller's."""
    from biooc.examples import figures as example_figures
    from biooc.examples import pages as example_pages
    from biooc.report import figures, pages, view3d

    d, target = load_result(path), Path(directory)
    if isinstance(d, ExampleData):
        figs = example_figures.write_figures(d, target)
        html = example_pages.example_page(d, directory=target.name, figures=figs,
                                          compare_link=link)  # fmt: skip
        return html, len(figs)
    specs = figures.write_figures(d, target)
    figs = [(stem, spec.caption) for spec, stem in specs]
    html = pages.result_page(
        d, directory=target.name, figures=figs, view_json=view3d.figure_json(d), compare_link=link
    )
    return html, len(figs)


def _pages(jobs: list[tuple[str, str, str | None]], workers: int):
    """(HTML, figure count) of each job of :func:`_result_page`, in order: on ``workers``
    spawned processes (one BLAS thread each, Ctrl-C left to this process, which stops them)
    when there are more jobs than one, else here."""
    if workers <= 1 or len(jobs) < 2:
        for job in jobs:
            yield _result_page(*job)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    from biooc._threads import init_worker, stop_pool

    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(jobs)),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=init_worker,
    )
    try:
        futures = [pool.submit(_result_page, *job) for job in jobs]
        for fut, (path, _, _) in zip(futures, jobs, strict=True):
            try:
                yield fut.result()
            except BrokenProcessPool:
                msg = f"{path}: the report's worker process died (killed, or out of memory)"
                raise ResultError(msg) from None
    except BaseException:  # Ctrl-C, a failed page, or the consumer stopped: stop the workers
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def build_site(
    paths: Sequence[str | Path],
    out_dir: str | Path,
    *,
    progress: Callable[[str], None] | None = None,
    workers: int = 1,
) -> Site:
    """Build the report site of ``paths`` in ``out_dir``.

    Parameters
    ----------
    paths : result files (.h5). out_dir : the site directory (created; replaced when it
        holds an earlier report). progress : called with a label after each page.
    workers : processes that draw the result pages' figures (default 1: this process; more
        are spawned, so a calling script needs the ``if __name__ == "__main__"`` guard). The
        comparison pages and the index are drawn here.

    Raises
    ------
    ResultError
        If a result file is missing, not a biooc result or incomplete (nothing is written),
        or ``out_dir`` cannot be written.
    """
    from biooc.examples import figures as example_figures
    from biooc.examples import pages as example_pages
    from biooc.report import compare, pages

    out_dir = Path(out_dir)
    datas = [load_result(p) for p in paths]
    if not datas:
        msg = "no result files given"
        raise ResultError(msg)
    _check_target(out_dir)
    js = plotly_js()
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent))
    except OSError as exc:
        msg = f"cannot write the report to {out_dir}: {exc.strerror or exc}"
        raise ResultError(msg) from exc
    try:
        shutil.copyfile(js, tmp / "plotly.min.js")
        static = resources.files("biooc.report") / "static"
        for name in STATIC:
            (tmp / name).write_bytes((static / name).read_bytes())
        taken: set[str] = set()
        slugs = [slug(d.path.stem, taken) for d in datas]
        group_of = groups(datas)
        compare_slugs = {key: slug(f"compare-{key[0]}", taken) for key in group_of}
        written, n_figures, jobs = [], 0, []
        for d, s in zip(datas, slugs, strict=True):
            (tmp / s).mkdir()
            key = group_key(d)
            link = f"{compare_slugs[key]}.html" if key in compare_slugs else None
            jobs.append((str(d.path), str(tmp / s), link))
        for d, s, (html, n_figs) in zip(datas, slugs, _pages(jobs, workers), strict=True):
            n_figures += n_figs
            written.append(_write(tmp / f"{s}.html", html))
            if progress:
                progress(d.path.name)
        comparisons = []
        for key, members in group_of.items():
            name, is_example = key
            s = compare_slugs[key]
            (tmp / s).mkdir()
            group = [datas[i] for i in members]
            entries = [(datas[i], f"{slugs[i]}.html") for i in members]
            if is_example:
                figs = example_figures.write_overlays(group, tmp / s)
                html = example_pages.example_compare_page(
                    name, entries, directory=s, figures=figs, description=group[0].description
                )
            else:
                figs = compare.write_overlays(group, tmp / s)
                html = pages.compare_page(
                    name,
                    entries,
                    directory=s,
                    figures=figs,
                    cross=compare.cross_table(group),
                    description=group[0].description,
                )
            n_figures += len(figs)
            written.append(_write(tmp / f"{s}.html", html))
            comparisons.append((name, f"{s}.html", len(members)))
            if progress:
                progress(f"compare {name}")
        index = pages.index_page(
            [(d, f"{s}.html") for d, s in zip(datas, slugs, strict=True)], comparisons
        )
        written.insert(0, _write(tmp / "index.html", index))
        (tmp / MARKER).write_text("biooc report site; `biooc report -o` may replace it\n")
        tmp.chmod(0o755)
        _replace(tmp, out_dir)
    except OSError as exc:
        msg = f"cannot write the report to {out_dir}: {exc.strerror or exc}"
        raise ResultError(msg) from exc
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return Site(out_dir, [out_dir / p.relative_to(tmp) for p in written], n_figures)


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path
