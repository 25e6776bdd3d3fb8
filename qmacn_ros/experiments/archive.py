"""The raw data of an experiment, committed, and the report rebuilt from it (docs/results.md).

    qmacn-results pack EXPERIMENT_DIR docs/results/NAME    # after qmacn-experiment
    qmacn-results rebuild docs/results/NAME                # tables + figures from raw.tar.xz
    qmacn-results rebuild-all docs/results                 # every report under docs/results
    qmacn-results unpack docs/results/NAME EXPERIMENT_DIR  # to grow it in a later session

``pack`` stores every run's per-episode metrics (metrics.csv, to 7 significant digits), evaluations
(eval_*.npz: per-step curves and per-episode metrics of the greedy inference episodes) and summary.json,
plus experiment.json (the resolved profile), in NAME/raw.tar.xz (xz-compressed; no networks).
``rebuild`` unpacks that archive into a temporary experiment folder and runs the same report as
``qmacn-experiment --report-only`` (qmacn_ros.experiments.report.write_report), writing NAME/results.md,
NAME/report.json (its claims tables as data), NAME/figures/*.png and, where NAME holds the experiment's
pre-stated claims (claims.yaml), NAME/claims.json. ``rebuild-all`` rebuilds every such folder under a root,
each once (also one reached through a symlink; a study's own ``uN`` folders only where they hold a
results.md), then every update-schedule study there (a folder with ``schedule.json``,
:mod:`.schedule_study`): all the generated reports and figures docs/results.md quotes.
``unpack`` restores the archive's finished runs into a new experiment folder, so that ``qmacn-experiment
--config NAME/profile.yaml --out EXPERIMENT_DIR`` skips them and trains only the rest of a grown plan (the
way an experiment longer than a session continues from what is committed).
"""

from __future__ import annotations

import io
import json
import shutil
import sys
import tarfile
import tempfile
from pathlib import Path

from qmacn_ros.experiments.experiment_cli import with_engine_of_old_folders
from qmacn_ros.experiments.plan import experiment_plan, rename_old_run_folders
from qmacn_ros.experiments.prestated import CLAIMS_FILE, load_claims
from qmacn_ros.experiments.prestated_report import CLAIMS_JSON
from qmacn_ros.experiments.report import REPORT_JSON, write_report
from qmacn_ros.experiments.schedule_study import build as build_schedule_study
from qmacn_ros.interface.profile import config_dict, load_config
from qmacn_ros.schema import ConfigError

RUN_FILES = ("metrics.csv", "summary.json", "eval_noisy.npz", "eval_noisy_strong.npz", "eval_trained.npz",
             "eval_untrained.npz")
ARCHIVE = "raw.tar.xz"
#: metrics.csv is stored with this many significant digits (the tables print 3; about half the archive size)
SIGNIFICANT_DIGITS = 7


def rounded_csv(text: str, digits: int = SIGNIFICANT_DIGITS) -> str:
    """``text`` (a CSV with a header) with every non-integer number to ``digits`` significant digits."""
    def cell(x: str) -> str:
        try:
            int(x)
            return x
        except ValueError:
            try:
                return f"{float(x):.{digits}g}"
            except ValueError:
                return x

    lines = text.splitlines()
    return "\n".join([lines[0], *(",".join(cell(x) for x in line.split(",")) for line in lines[1:])]) + "\n"


def finished_runs(experiment: Path) -> list[Path]:
    """The run folders of an experiment folder that finished (their summary.json exists)."""
    return sorted(p.parent for p in experiment.glob("runs/*/seed*/summary.json"))


def pack(experiment: Path, dest: Path) -> Path:
    """Write dest/raw.tar.xz with experiment.json and the small files of every finished run."""
    if not (experiment / "experiment.json").is_file():
        raise ConfigError("", f"{experiment} is not a qmacn-experiment folder (no experiment.json)")
    dest.mkdir(parents=True, exist_ok=True)
    archive = dest / ARCHIVE
    runs = finished_runs(experiment)
    with tarfile.open(archive, "w:xz", preset=9) as tar:
        tar.add(experiment / "experiment.json", arcname="experiment.json")
        for run in runs:
            for name in RUN_FILES:
                if not (run / name).is_file():
                    continue
                arcname = str((run / name).relative_to(experiment))
                if name == "metrics.csv":
                    data = rounded_csv((run / name).read_text()).encode()
                    info = tarfile.TarInfo(arcname)
                    info.size, info.mtime = len(data), int((run / name).stat().st_mtime)
                    tar.addfile(info, io.BytesIO(data))
                else:
                    tar.add(run / name, arcname=arcname)
    print(f"packed {len(runs)} finished runs into {archive} ({archive.stat().st_size / 2**20:.1f} MiB)")
    return archive


def rebuild(dest: Path) -> Path:
    """dest/results.md and dest/figures/ from dest/raw.tar.xz and dest/profile.yaml."""
    archive, profile = dest / ARCHIVE, dest / "profile.yaml"
    for needed in (archive, profile):
        if not needed.is_file():
            raise ConfigError("", f"missing {needed}")
    project = load_config(profile)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        with tarfile.open(archive, "r:xz") as tar:
            tar.extractall(root, filter="data")
        rename_old_run_folders(root)
        stamp = with_engine_of_old_folders(json.loads((root / "experiment.json").read_text())["config"])
        if json.loads(json.dumps(config_dict(project))) != stamp:
            print(f"warning: {profile} differs from the profile the runs were made with", file=sys.stderr)
        claims = load_claims(dest / CLAIMS_FILE) if (dest / CLAIMS_FILE).is_file() else None
        report = write_report(project, experiment_plan(project), root, claims)
        shutil.copy(report, dest / "results.md")
        shutil.copy(root / REPORT_JSON, dest / REPORT_JSON)
        if claims is not None:
            shutil.copy(root / CLAIMS_JSON, dest / CLAIMS_JSON)
        figures = dest / "figures"
        shutil.rmtree(figures, ignore_errors=True)
        shutil.copytree(root / "figures", figures)
    print(f"wrote {dest / 'results.md'} and {figures}/")
    return dest / "results.md"


def unpack(dest: Path, experiment: Path) -> list[Path]:
    """Extract dest/raw.tar.xz into the new folder ``experiment``; the finished runs restored."""
    archive = dest / ARCHIVE
    if not archive.is_file():
        raise ConfigError("", f"missing {archive}")
    if experiment.exists() and any(experiment.iterdir()):
        raise ConfigError("", f"{experiment} is not empty: unpack into a new folder (nothing is overwritten)")
    experiment.mkdir(parents=True, exist_ok=True)
    with tarfile.open(archive, "r:xz") as tar:
        tar.extractall(experiment, filter="data")
    rename_old_run_folders(experiment)
    runs = finished_runs(experiment)
    print(f"unpacked {len(runs)} finished runs into {experiment}")
    return runs


def experiment_folders(root: Path) -> list[Path]:
    """Every folder under root holding an archive and its profile, each once (by its own path rather
    than a symlink's), except a schedule study's own ``uN`` folders without a report of their own: the
    study's report covers them (one with a committed results.md, e.g. a full-scale experiment, is rebuilt)."""
    found: dict[Path, Path] = {}
    for archive in sorted(root.rglob(ARCHIVE)):
        folder, real = archive.parent, archive.parent.resolve()
        in_study = (real.parent / "schedule.json").is_file() and not (real / "results.md").is_file()
        if not (folder / "profile.yaml").is_file() or in_study:
            continue
        if real not in found or folder.absolute() == real:
            found[real] = folder
    return sorted(found.values())


def schedule_studies(root: Path) -> list[Path]:
    """Every update-schedule study folder under root (the ones :mod:`.schedule_study` wrote)."""
    return sorted(p.parent for p in root.rglob("schedule.json"))


def rebuild_all(root: Path) -> list[Path]:
    """Rebuild every experiment report, then every schedule study, under root; the reports written."""
    if not root.is_dir():
        raise ConfigError("", f"{root} is not a folder")
    experiments, studies = experiment_folders(root), schedule_studies(root)
    if not experiments:
        raise ConfigError("", f"{root}: no folder with {ARCHIVE} and profile.yaml")
    written = [rebuild(folder) for folder in experiments]
    return written + [build_schedule_study(study) for study in studies]
