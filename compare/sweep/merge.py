"""Join the finished runs of several output folders of one sweep: :func:`merge_sweeps`.

A long sweep is often made in parts: ``--only`` subsets on one machine after another, or
copies of the sweep file with fewer seeds and μ on several machines.  Their runs carry the
same ids and keys as the full sweep's (a key hashes everything that determines a run, not
the file it was listed in), so their index rows and files can be joined into the full
sweep's folder.  The merge checks every row against the sweep file's own plan
(:func:`~compare.sweep.plan.expand_runs`): a row of a run that the sweep does not have, or
that was made with other settings (another key), is refused; a run finished in two places
must have the same φ and Z in both.  Nothing is computed; the index, ``sweep.json`` and the
seed summary (``summary.md``, ``summary.json``) of the destination are rewritten atomically.

A source may be an output folder (``<dir>/index.jsonl``, with or without its
``packings/``) or an index file.  A folder that keeps only its index (the committed
``docs/paper-sweep-n10000/``) keeps its finished rows on a merge, as it would not on
``--resume``, which rebuilds rows from files.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import shutil
from pathlib import Path

from .config import SweepConfig, load_sweep
from .index import (
    INDEX_NAME,
    SUMMARY_NAME,
    inspect_run,
    output_lock,
    prepare_rows,
    read_index,
    run_path,
    run_wall_s,
    write_index,
    write_json,
)
from .plan import expand_runs
from .summary import read_index as read_index_file
from .summary import write_summary

FINISHED = ("done", "unconverged")


@dataclasses.dataclass
class MergeResult:
    """Outcome of :func:`merge_sweeps`.

    Attributes
    ----------
    outdir : Path
        The destination folder.
    rows : list of dict
        Its index rows after the merge, in plan order.
    added : list of str
        Ids of the runs that the sources added.
    copied : list of str
        Ids of those whose packing file was copied too.
    already : list of str
        Ids of finished source rows that the destination had already (same key, φ and Z).
    """

    outdir: Path
    rows: list
    added: list
    copied: list
    already: list

    @property
    def done(self) -> list:
        return [r for r in self.rows if r["status"] in FINISHED]

    @property
    def pending(self) -> list:
        return [r for r in self.rows if r["status"] not in FINISHED]


def source_index(source, what: str = "merge source") -> tuple[Path, list[dict]]:
    """(folder, rows) of a sweep given as its output folder or as its ``index.jsonl``; ``what``
    names it in the error."""
    source = Path(source)
    folder = source if source.is_dir() else source.parent
    path = folder / INDEX_NAME if source.is_dir() else source
    if not path.is_file():
        raise FileNotFoundError(
            f"{what} {source}: no {INDEX_NAME} there; give a sweep's output folder or its index file"
        )
    return folder, read_index_file(path)


def _same_result(a: dict, b: dict) -> bool:
    """Whether two finished rows of one key report the same packing (φ and Z of the analysis;
    the index holds no NaN, :func:`~compare.sweep.index.json_clean` writes it as null)."""
    x, y = a.get("analysis") or {}, b.get("analysis") or {}
    return all(x.get(k) is None or y.get(k) is None or x[k] == y[k] for k in ("phi", "Z"))


def merge_sweeps(config: SweepConfig | str, outdir, sources, *, copy_files: bool = True, event=None) -> MergeResult:
    """Join the finished runs of ``sources`` into the sweep's output folder ``outdir``.

    Parameters
    ----------
    config : SweepConfig or path of a sweep file
        The (full) sweep whose plan every row is checked against.
    outdir : path
        Destination folder; created if missing.  Its own finished rows are kept: those whose
        files are there (as on ``--resume``) and those of its index whose files are missing.
    sources : iterable of path
        Output folders or ``index.jsonl`` files of runs of the same sweep (subset files
        included).  Only their ``done`` and ``unconverged`` rows are taken.
    copy_files : bool
        Copy a source's packing file (``<source>/packings/<id>.h5``) when it is there and
        complete; the row is merged either way.  Where the file is there, the row's ``wall_s``
        is read from it (:func:`~compare.sweep.index.run_wall_s`: a resumed run's whole time,
        which an index of an older version did not have).
    event : callable, optional
        ``event(text)`` for each note (default: none).

    Returns
    -------
    MergeResult

    Raises
    ------
    ValueError
        A source row is of a run the sweep does not have, or has another key than the plan
        (other scene, options, generator or analysis), or reports another φ or Z than the
        destination's finished row of the same key.
    FileNotFoundError
        A source has no index.
    """
    if not isinstance(config, SweepConfig):
        config = load_sweep(config)
    note = event if event is not None else (lambda text: None)
    sources = list(sources)  # read twice: merged, then listed in sweep.json
    specs = expand_runs(config)
    by_id = {s.id: s for s in specs}
    outdir = Path(outdir).resolve()
    outdir.mkdir(parents=True, exist_ok=True)
    added, copied, already = [], [], []

    def check(row: dict, where) -> None:
        spec = by_id.get(row.get("id"))
        if spec is None:
            raise ValueError(
                f"{where}: run {row.get('id')!r} is not a run of sweep {config.name!r} "
                f"({config.path}); merge only output folders of this sweep or of subsets of it"
            )
        if row.get("key") != spec.key:
            raise ValueError(
                f"{where}: run {spec.id} was made with other settings than this sweep file "
                f"(key {row.get('key')} against the plan's {spec.key}: scene, relax options, "
                "generator or analysis differ); rerun it with this sweep file instead of merging it"
            )

    with output_lock(outdir):
        rows = prepare_rows(outdir, specs, True, note)
        own = outdir / INDEX_NAME
        if own.is_file():  # finished rows whose files are not here (an index kept without its packings)
            for row in read_index(outdir):
                if row.get("status") not in FINISHED:
                    continue
                check(row, own)
                if rows[row["id"]]["status"] not in FINISHED and not run_path(outdir, by_id[row["id"]]).exists():
                    rows[row["id"]] = row

        for source in sources:
            folder, src_rows = source_index(source)
            if folder.resolve() == outdir:
                continue
            for row in src_rows:
                if row.get("status") not in FINISHED:
                    continue
                check(row, folder / INDEX_NAME)
                spec = by_id[row["id"]]
                if rows[spec.id]["status"] in FINISHED:
                    if not _same_result(rows[spec.id], row):
                        a, b = rows[spec.id].get("analysis") or {}, row.get("analysis") or {}
                        raise ValueError(
                            f"{folder}: run {spec.id} has the plan's key but another result than in {outdir} "
                            f"(φ {b.get('phi')} against {a.get('phi')}, Z {b.get('Z')} against {a.get('Z')}); "
                            "the same key must give the same bits, so one of the two runs is not this "
                            "sweep's: delete the wrong one before merging"
                        )
                    already.append(spec.id)
                    continue
                src_file = folder / row["path"] if row.get("path") else run_path(folder, spec)
                dest_file = run_path(outdir, spec)
                state, info = inspect_run(src_file, spec) if src_file.is_file() else ("missing", None)
                if state == "done":  # the file's whole wall time: an older index counted a resumed run's last part
                    row = dict(row, wall_s=run_wall_s(info))
                if copy_files and state == "done":
                    from hardpack.atomic import atomic_path

                    dest_file.parent.mkdir(exist_ok=True)
                    with atomic_path(dest_file) as tmp:
                        shutil.copyfile(src_file, tmp)
                    copied.append(spec.id)
                row = dict(row, path=str(dest_file.relative_to(outdir)))  # the rest as the source wrote it
                rows[spec.id] = row
                added.append(spec.id)
                note(f"merged {spec.id} from {folder}")

        ordered = [rows[s.id] for s in specs]
        write_index(outdir, ordered)
        summary_path = outdir / SUMMARY_NAME
        summary = {}
        if summary_path.is_file():
            summary = json.loads(summary_path.read_text(encoding="utf-8"))
        summary.setdefault("name", config.name)
        summary.setdefault("sweep_file", config.path)
        summary.setdefault("config", config.to_dict())
        summary["runs"] = len(specs)
        summary["done"] = sum(r["status"] in FINISHED for r in ordered)
        summary.setdefault("merges", []).append(
            {
                "time": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                "sources": [str(Path(s)) for s in sources],
                "added": list(added),
                "copied": list(copied),
            }
        )
        write_json(summary_path, summary)
        write_summary(outdir, ordered)
    return MergeResult(outdir=outdir, rows=ordered, added=added, copied=copied, already=already)
