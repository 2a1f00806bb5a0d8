"""Run the report's experiments and write ``DIR/claims.json``, ``DIR/figures/``,
``DIR/run.json`` and ``DIR/index.html`` (``qcm reproduce``).

Everything is written into a hidden staging folder beside ``DIR`` (``.DIR.reproduce-PID``)
which replaces ``DIR`` by a rename once the whole run is done: an interrupted or killed run
leaves ``DIR`` exactly as it was (a stale staging folder of a killed run is removed by the
next run). With ``only`` the staging folder starts as a copy of ``DIR``, and the claims of
the other sections are kept from its ``claims.json``, so the page always shows the whole
report. ``DIR`` is replaced only when it is a folder this command wrote (it holds a
``run.json``) or empty; anything else is refused.

Worker processes (``jobs > 1``, :func:`qcmotion.analysis.workers.run_tasks`) die with their
parent: each sets ``PR_SET_PDEATHSIG`` (Linux) and runs a watchdog thread that exits when the
parent's pid changes; they ignore SIGINT, so Ctrl-C reaches the driver only, which cancels
what is pending and kills them at once.

Example:
    >>> import tempfile
    >>> summary = reproduce(tempfile.mkdtemp(), quick=True, only="1.3")  # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import shutil
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from qcmotion.analysis.workers import run_tasks
from qcmotion.core.system import HybridSystem, InputError
from qcmotion.experiments import SECTION_MODULES, registry
from qcmotion.experiments.base import Claim, Context, Experiment, Result
from qcmotion.io.store import write_json

__all__ = ["reproduce", "load_claims", "verdict_counts"]

_STAGE = ".reproduce-"


def load_claims(out: str | os.PathLike) -> list[dict[str, Any]]:
    """The claims of ``out/claims.json`` (empty list when there is none or it is unreadable).

    Arguments:
        out: the output folder.

    Returns:
        The list of claim records.
    """
    path = Path(out) / "claims.json"
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    return data if isinstance(data, list) else []


def verdict_counts(records: list[dict[str, Any]]) -> dict[str, int]:
    """Number of claims per verdict, and of claims not measured.

    Example:
        >>> verdict_counts([{"verdict": "partly", "measured": {}},
        ...                 {"verdict": "not reproduced", "measured": {"error": "x"}}])
        {'reproduced': 0, 'not reproduced': 1, 'partly': 1, 'not measured': 1}
    """
    out = {"reproduced": 0, "not reproduced": 0, "partly": 0, "not measured": 0}
    for r in records:
        v = r.get("verdict", "not reproduced")
        out[v] = out.get(v, 0) + 1
        if "error" in (r.get("measured") or {}):
            out["not measured"] += 1
    return out


def _save_figures(res: Result, out: Path) -> dict[str, str]:
    from qcmotion.viz.plots import save_figure

    paths = {}
    for f in res.figures:
        rel = f"figures/{f.name}.png"
        save_figure(f.figure, out / rel)
        f.figure = None
        paths[f.name] = rel
    return paths


def _run_one(exp: Experiment, ctx: Context, out: Path) -> tuple[list[Claim], dict[str, str],
                                                                float]:
    """Execute one experiment and save its figures; claims cite the figure files."""
    res = exp.execute(ctx)
    paths = _save_figures(res, out)
    for c in res.claims:
        c.figure = paths.get(c.figure) if c.figure else None
    return res.claims, {paths[f.name]: f.caption for f in res.figures}, res.seconds


def _worker(section: str, key: str, quick: bool, seed: int, out: str):
    """Run experiment ``key`` of ``section`` in a worker process (figures drawn with Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    exp = next(e for e in registry(section) if e.key == key)
    return _run_one(exp, Context(quick=quick, seed=seed, warm=True), Path(out))


def _execute_all(exps: list[Experiment], ctx: Context, out: Path, jobs: int, bar, task):
    """Results of every experiment, in ``exps`` order (``jobs`` worker processes)."""
    if jobs <= 1 or len(exps) <= 1:
        results = []
        for exp in exps:
            bar.update(task, description=f"§{exp.section} {exp.title[:48]}")
            results.append(_run_one(exp, ctx, out))
            bar.advance(task)
        return results
    results: list = [None] * len(exps)
    tasks = [(e.section, e.key, ctx.quick, ctx.seed, str(out)) for e in exps]
    bar.update(task, description=f"{len(exps)} experiments on {jobs} processes")
    with contextlib.closing(run_tasks(_worker, tasks, workers=jobs)) as done:
        for i, result in done:
            results[i] = result
            bar.update(task, description=f"done §{exps[i].section} {exps[i].title[:40]}")
            bar.advance(task)
    return results


def _progress(enabled: bool):
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                    TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                    disable=not enabled, transient=False)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stage(out: Path, keep: bool) -> Path:
    """A fresh staging folder beside ``out`` (a copy of ``out`` when ``keep``); stale ones
    of dead runs are removed first.

    Raises:
        InputError: ``out`` is a file, or a folder this command did not write, or its
            parent cannot be written.
    """
    if out.exists() and not out.is_dir():
        raise InputError(f"--out '{out}': exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / "run.json").is_file():
        raise InputError(f"--out '{out}': the folder exists and was not written by qcm "
                         "reproduce (no run.json); choose another folder")
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out '{out}': cannot create its parent folder ({exc.strerror})") \
            from None
    for old in parent.glob(f".{out.name}{_STAGE}*"):
        pid = old.name.rsplit("-", 1)[-1]
        if pid.isdigit() and not _pid_alive(int(pid)):
            shutil.rmtree(old, ignore_errors=True)
    stage = parent / f".{out.name}{_STAGE}{os.getpid()}"
    shutil.rmtree(stage, ignore_errors=True)
    try:
        if keep and out.is_dir():
            shutil.copytree(out, stage)
        (stage / "figures").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        raise InputError(f"--out '{out}': cannot write beside it ({exc.strerror})") from None
    return stage


def _swap(stage: Path, out: Path) -> None:
    """Put ``stage`` in the place of ``out`` (two renames; the old folder removed after)."""
    old = None
    if out.exists():
        old = stage.with_name(stage.name + ".old")
        os.rename(out, old)
    os.rename(stage, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def reproduce(out: str | os.PathLike, quick: bool = False, only: str | None = None,
              models: Mapping[str, HybridSystem] | None = None, progress: bool = False,
              seed: int = 0, jobs: int = 1) -> dict[str, Any]:
    """Run the experiments, write the figures, ``claims.json``, ``run.json`` and
    ``index.html`` into ``out`` (all at once, see the module docstring).

    Arguments:
        out: output folder.
        quick: coarse grids and short runs (the CI setting).
        only: run a single report section (``"1.3"``, ``"3.2"``, ``"3.3"``, ``"5.1"``,
            ``"5.2"``); the other sections' claims are kept from an existing run.
        models: substitutes for catalogued models, by name (see
            :class:`~qcmotion.experiments.base.Context`).
        progress: show a rich progress bar.
        seed: seed of the experiments' random draws.
        jobs: worker processes running experiments side by side; 1 runs them in this
            process, as do substitute ``models`` (they need not be picklable).

    Returns:
        A summary: ``verdicts`` (count per verdict), ``claims`` (reproduced/total),
        ``not_reproduced``, ``partly`` and ``not_measured`` (ids), ``seconds``, ``files``.

    Raises:
        InputError: ``out`` cannot be used (see :func:`_stage`).
    """
    import matplotlib

    matplotlib.use("Agg")
    outp = Path(out)
    exps: list[Experiment] = registry(only)
    stage = _stage(outp, keep=only is not None)
    try:
        summary = _reproduce_into(stage, exps, quick, only, models, progress, seed, jobs)
        _swap(stage, outp)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    summary["files"] = {k: str(outp / Path(v).name) for k, v in summary["files"].items()}
    return summary


def _reproduce_into(stage: Path, exps: list[Experiment], quick: bool, only: str | None,
                    models, progress: bool, seed: int, jobs: int) -> dict[str, Any]:
    from qcmotion.experiments.html import write_index

    ctx = Context(quick=quick, models=models, seed=seed)
    t0 = time.perf_counter()
    with _progress(progress) as bar:
        task = bar.add_task("reproduce", total=len(exps))
        results = _execute_all(exps, ctx, stage, 1 if models else jobs, bar, task)
    claims: list[Claim] = []
    captions: dict[str, str] = {}
    timings: dict[str, float] = {}
    titles: dict[str, str] = {}
    for exp, (cl, caps, secs) in zip(exps, results, strict=True):
        claims.extend(cl)
        captions.update(caps)
        timings[exp.key] = round(secs, 3)
        titles[exp.key] = exp.title
    records = [c.to_json() for c in claims]
    if only is not None:
        ran = {e.section for e in exps}
        order = list(SECTION_MODULES)
        kept = [r for r in load_claims(stage) if r.get("section") not in ran]
        records = sorted(kept + records, key=lambda r: order.index(r["section"])
                         if r.get("section") in order else len(order))
        captions = {**_load_run(stage).get("captions", {}), **captions}
    seconds = time.perf_counter() - t0
    counts = verdict_counts(records)
    run = {"quick": quick, "only": only, "jobs": jobs, "seed": seed,
           "seconds": round(seconds, 2), "verdicts": counts, "experiments": timings,
           "titles": titles, "captions": captions, "python": platform.python_version(),
           "finished": time.strftime("%Y-%m-%d %H:%M:%S")}
    files = {"claims": write_json(records, stage / "claims.json"),
             "run": write_json(run, stage / "run.json")}
    files["index"] = write_index(stage, records, run)

    def ids(pred):
        return [r["id"] for r in records if pred(r)]

    return {"verdicts": counts, "claims": f"{counts['reproduced']}/{len(records)}",
            "not_reproduced": ids(lambda r: r["verdict"] == "not reproduced"
                                  and "error" not in r["measured"]),
            "partly": ids(lambda r: r["verdict"] == "partly"),
            "not_measured": ids(lambda r: "error" in r["measured"]),
            "seconds": round(seconds, 2), "files": files}


def _load_run(out: Path) -> dict[str, Any]:
    try:
        data = json.loads((out / "run.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}
