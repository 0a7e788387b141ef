"""Study output folders that cannot lose data: staged, swapped into place when complete, resumable.

A study never writes into its target folder directly. It writes into a staging folder beside it,
``<target>.partial``, and only a complete study is moved into place (:meth:`StudyOutput.commit`):

* the target is an mcttool study when it holds the manifest ``mcttool-study.json``; a non-empty
  folder without one (a sweep, your own files) is refused unless ``force=True``, and even then
  its files are kept;
* the swap is two renames (old target aside, staging in), so the target always holds the old
  complete study, the new complete one or -- for an instant -- nothing, never a mix; a swap cut
  short is undone the next time (the old study is renamed back);
* files are deleted only if the manifest of a study lists them (this module wrote them) and
  they still have the digest it recorded; files someone else put into a study folder, or
  edited there, are moved into the new one (under ``kept-files/`` where the new study wrote a
  file of that name);
* a study that fails or is interrupted leaves the target untouched and the staging folder with
  what finished, marked in its manifest (``state``: ``"failed"`` or ``"interrupted"``);
* every run is recorded with the hash of the configuration that produced it
  (:func:`run_config_hash`); a rerun reuses a run whose hash matches, from the staging folder
  or from the previous complete study, and runs only the rest.

Usage::

    with StudyOutput(target, config_hash, force=False) as out:
        for key, h in runs.items():           # key "profile/planner"
            if out.has_run(key, h):
                continue                      # reused: out.run_path(...) holds it
            out.begin_run(key, h)
            ...write out.run_path(profile, planner)...
            out.finish_run(key)
        ...write results into out.dir...
        out.commit()                          # or leave without: stays staged as "failed"
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import os
import shutil
from pathlib import Path

MANIFEST = "mcttool-study.json"
FORMAT = "mcttool-study-1"
#: Suffix of the staging folder beside the target.
STAGING_SUFFIX = ".partial"


class OutputFolderError(ValueError):
    """A target folder the study may not write into (the message says why and what to do)."""


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def run_config_hash(config, profile: str, planner: str, params=None) -> str:
    """Hash of everything one study run depends on (16 hex digits).

    The study settings except the lists of profiles and planners and the number of workers (a
    run does not depend on which other runs share the study, nor on where it runs), the run's
    profile and planner, the contents of its data file and of the DQN model it loads, the module
    file of each user's part it names as ``"package.module:attr"``
    (:func:`mcttool.registry.part_sources`), the plant parameters and the mcttool version.
    """
    import mcttool
    from mcttool.params import Params
    from mcttool.registry import part_sources

    settings = dataclasses.asdict(config)
    for key in ("profiles", "planners", "jobs", "data", "model"):
        settings.pop(key, None)
    data = (config.data or {}).get(profile)
    model = None
    if planner == "dqn":
        from mcttool.planning.dqn import DEFAULT_MODEL

        model = file_digest(config.model or DEFAULT_MODEL)
    key = {"settings": settings, "profile": profile, "planner": planner,
           "data": file_digest(data) if data else None, "model": model,
           "params": (params or Params.preset()).to_dict(),
           "version": getattr(mcttool, "__version__", "")}
    parts = part_sources((profile, planner, config.forecaster, config.controller))
    if parts:       # left out without user parts: the hashes of earlier studies stay valid
        key["parts"] = parts
    text = json.dumps(key, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def read_manifest(folder: str | Path) -> dict | None:
    """The study manifest of ``folder`` (None when it has none or it is not ours)."""
    path = Path(folder) / MANIFEST
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("format") == FORMAT else None


class StudyOutput:
    """The staging folder of one study and its swap into ``target`` (see the module docstring).

    Parameters
    ----------
    target : path
        The study folder the user asked for.
    config_hash : str, optional
        Hash of the whole study's configuration (recorded in the manifest).
    force : bool
        Accept a non-empty target that is not an mcttool study (its files are kept).

    Raises
    ------
    OutputFolderError
        On entering: the target is a file, a non-empty folder that is not a study (without
        ``force``), or the staging folder's name is taken by something that is not ours.
    """

    def __init__(self, target: str | Path, config_hash: str | None = None, force: bool = False):
        self.target = Path(target)
        self.staging = self.target.with_name(self.target.name + STAGING_SUFFIX)
        self.config_hash = config_hash
        self.force = force
        self.runs: dict[str, dict] = {}
        self.committed = False
        self.reused: list[str] = []

    # ---- the folder runs and results are written into ----------------------------------------
    @property
    def dir(self) -> Path:
        """The staging folder (write results here; it becomes the target on commit)."""
        return self.staging

    def run_path(self, profile: str, planner: str) -> Path:
        """Where the run ``profile/planner`` is (or is to be) written."""
        return self.staging / "runs" / f"{profile}_{planner}.nc"

    # ---- life cycle ------------------------------------------------------------------------
    def __enter__(self) -> "StudyOutput":
        self._recover_swap()
        self._check_target()
        self._prepare_staging()
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if self.committed:
            return False
        state = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
        self._settle_pending()
        self._write_manifest(state)
        if isinstance(exc, KeyboardInterrupt):
            raise KeyboardInterrupt(f"{len(self._done())} finished run(s) kept in "
                                    f"{self.staging} ({self.target} untouched); the same "
                                    "command resumes them") from exc
        return False

    def _check_target(self) -> None:
        t = self.target
        if t.exists() and not t.is_dir():
            raise OutputFolderError(f"--out {t} is a file; give a folder")
        if self._aside().exists():
            raise OutputFolderError(f"{self._aside()} is left from an interrupted swap; move "
                                    "it away (it holds files of the earlier study)")
        if t.is_dir() and any(t.iterdir()) and read_manifest(t) is None and not self.force:
            raise OutputFolderError(
                f"--out {t} is a non-empty folder that is not an mcttool study (no {MANIFEST}); "
                "choose a new or empty folder, or pass --force to write the study beside its "
                "files (none of them is deleted)")

    def _prepare_staging(self) -> None:
        s = self.staging
        if s.exists():
            manifest = read_manifest(s)
            if manifest is None or not s.is_dir():
                raise OutputFolderError(f"{s} exists and is not a staged mcttool study; move it "
                                        f"away (the study stages its output there)")
            # files of the interrupted attempt that are not recorded finished runs go
            self.runs = {k: r for k, r in manifest.get("runs", {}).items()
                         if r.get("state") == "done" and (s / r["file"]).is_file()}
            keep = {r["file"] for r in self.runs.values()} | {MANIFEST}
            for path in sorted(s.rglob("*"), reverse=True):
                rel = path.relative_to(s).as_posix()
                if path.is_file() and rel not in keep:
                    path.unlink()
                elif path.is_dir() and not any(path.iterdir()):
                    path.rmdir()
        s.mkdir(parents=True, exist_ok=True)
        self._write_manifest("running")

    # ---- runs -----------------------------------------------------------------------------
    def has_run(self, key: str, run_hash: str) -> bool:
        """Whether the run ``key`` with this configuration hash is already done (reused).

        A matching run of the previous complete study in the target is linked into the
        staging folder. A staged run of another configuration is removed.
        """
        rec = self.runs.get(key)
        if rec is not None:
            if rec["hash"] == run_hash and (self.staging / rec["file"]).is_file():
                self.reused.append(key)
                return True
            (self.staging / rec["file"]).unlink(missing_ok=True)
            del self.runs[key]
        old = (read_manifest(self.target) or {}).get("runs", {}).get(key)
        if old and old.get("hash") == run_hash and (self.target / old["file"]).is_file():
            dst = self.staging / old["file"]
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.unlink(missing_ok=True)
            try:
                os.link(self.target / old["file"], dst)
            except OSError:
                shutil.copy2(self.target / old["file"], dst)
            self.runs[key] = {"hash": run_hash, "file": old["file"], "state": "done"}
            self._write_manifest("running")
            self.reused.append(key)
            return True
        return False

    def begin_run(self, key: str, run_hash: str, path: str | Path | None = None) -> None:
        """Record that the run ``key`` is being computed into ``path`` (default run_path)."""
        if path is None:
            profile, planner = key.split("/", 1)
            path = self.run_path(profile, planner)
        rel = Path(path).relative_to(self.staging).as_posix()
        self.runs[key] = {"hash": run_hash, "file": rel, "state": "pending"}
        self._write_manifest("running")

    def finish_run(self, key: str) -> None:
        """The run ``key`` is complete on disk (reused by a rerun of the same configuration)."""
        self.runs[key]["state"] = "done"
        self._write_manifest("running")

    def drop_run(self, key: str) -> None:
        """The run ``key`` failed: forget it and remove its file if one was written."""
        rec = self.runs.pop(key, None)
        if rec:
            (self.staging / rec["file"]).unlink(missing_ok=True)
        self._write_manifest("running")

    def _done(self) -> list[str]:
        return [k for k, r in self.runs.items() if r["state"] == "done"]

    def _settle_pending(self) -> None:
        """Runs cut short: keep a file that opens completely, remove any other."""
        for key, rec in list(self.runs.items()):
            if rec["state"] != "pending":
                continue
            path = self.staging / rec["file"]
            if path.is_file() and _complete_netcdf(path):
                rec["state"] = "done"
            else:
                path.unlink(missing_ok=True)
                del self.runs[key]

    # ---- manifest and swap ----------------------------------------------------------------
    def _write_manifest(self, state: str, files: list[str] | None = None,
                        digests: dict[str, str] | None = None) -> None:
        data = {"format": FORMAT, "tool": "mcttool study", "state": state,
                "config_hash": self.config_hash,
                "written": datetime.datetime.now(datetime.timezone.utc).isoformat(
                    timespec="seconds"),
                "runs": self.runs}
        if files is not None:
            data["files"] = files
            data["digests"] = digests or {}
        tmp = self.staging / (MANIFEST + ".tmp")
        tmp.write_text(json.dumps(data, indent=1) + "\n")
        os.replace(tmp, self.staging / MANIFEST)

    def commit(self, keep_runs: set[str] | None = None) -> Path:
        """Move the complete study into place; returns the target.

        Parameters
        ----------
        keep_runs : set of str, optional
            The run keys of this study; other staged runs (of an earlier configuration) are
            removed before the swap.
        """
        if keep_runs is not None:
            for key in [k for k in self.runs if k not in keep_runs]:
                (self.staging / self.runs.pop(key)["file"]).unlink(missing_ok=True)
        files = sorted(p.relative_to(self.staging).as_posix() for p in self.staging.rglob("*")
                       if p.is_file() and p.name != MANIFEST)
        run_files = {r["file"] for r in self.runs.values()}
        # the digests tell a later swap which outputs someone edited since (those are kept)
        digests = {f: file_digest(self.staging / f) for f in files if f not in run_files}
        self._write_manifest("complete", files, digests)
        t = self.target
        if t.is_dir() and not any(t.iterdir()):
            t.rmdir()
        if not t.exists():
            t.parent.mkdir(parents=True, exist_ok=True)
            os.rename(self.staging, t)
        else:
            self._swap()
        self.committed = True
        return t

    def _aside(self) -> Path:
        return self.target.with_name(f".{self.target.name}.replaced")

    def _swap(self) -> None:
        """Old target aside, staging in, then the old folder's files that are not ours moved
        into the new one and its own files deleted.

        A file is ours if the old manifest lists it and, where it recorded a digest, the file
        still has it: an output someone edited since is kept like a foreign file.
        """
        t, aside = self.target, self._aside()
        old_manifest = read_manifest(t) or {}
        ours = set(old_manifest.get("files", [])) | {MANIFEST}
        ours |= {r["file"] for r in old_manifest.get("runs", {}).values()}
        digests = old_manifest.get("digests", {})
        os.rename(t, aside)
        os.rename(self.staging, t)
        for path in sorted(aside.rglob("*"), key=lambda p: len(p.parts)):
            if not path.exists() or not path.is_file():
                continue
            rel = path.relative_to(aside).as_posix()
            if rel in ours and (rel not in digests or file_digest(path) == digests[rel]):
                path.unlink()
                continue
            dst = t / rel
            if dst.exists():  # a foreign file with the name of a study output: keep it aside
                dst = t / "kept-files" / rel    # shallower first: a kept one is never replaced
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.rename(path, dst)
        for path in sorted(aside.rglob("*"), reverse=True):
            if path.is_dir() and not any(path.iterdir()):
                path.rmdir()
        aside.rmdir()

    def _recover_swap(self) -> None:
        """Undo a swap cut short between its two renames (the old study back in place)."""
        aside = self._aside()
        if aside.is_dir() and not self.target.exists():
            os.rename(aside, self.target)


def _complete_netcdf(path: Path) -> bool:
    """Whether a NetCDF file opens and the last element of every variable reads."""
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            for var in ds.data_vars.values():
                if var.size:
                    var[(-1,) * var.ndim].values
        return True
    except (OSError, ValueError, KeyError, RuntimeError, IndexError):
        return False
