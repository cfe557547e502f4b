"""One run's output folder: files staged apart, then committed whole under a lock.

``pgpp plan --out D`` writes ``path.csv``, ``path.json``, ``result.json`` and ``plan.png``
(and ``--rerun FILE.rrd`` a recording). Written one by one into ``D``, an interrupt, a
failed plan after a solved one, or a second run into the same folder left mixes: a new path
beside an old ``result.json`` marked solved, a stale ``path.csv`` beside a failed result, a
truncated or interleaved ``.rrd``. Here instead:

- Every file of the run is written into a private staging folder inside ``D``
  (``D/.pgpp-staging-XXXX/``), and the recording to a temporary name beside its target
  (``.NAME.XXXX.partial.rrd``). Creating them at the start also proves ``D`` writable
  before any planning.
- :meth:`RunOutputs.commit` renames them into place with SIGINT and SIGTERM held back and
  an exclusive ``flock`` on each target folder: ``result.json`` is removed first and renamed
  into place last, and every file an earlier run wrote there that this one did not (an
  output name, or a recording listed in ``D/.pgpp-run.json``, the manifest of the files of
  the run that wrote last) is removed, so ``D`` holds the files of exactly one run, the
  previous or this one, never a mix. Two runs into one folder commit one after the other;
  the last one wins whole. Nothing else in ``D`` is touched.
- :meth:`RunOutputs.discard` (an interrupt, an error) removes the staged files, leaving the
  previous run untouched.

Only a power cut or SIGKILL in the microseconds of the renames can leave a folder between
runs, and then without its ``result.json`` (the marker of a complete run).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import secrets
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from pgpp_geo.signals import signals_held

__all__ = [
    "MANIFEST_NAME",
    "OUTPUT_NAMES",
    "RESULT_NAME",
    "RunOutputs",
    "out_dir_value",
]

# Every file name a plan writes into --out; a commit removes the ones its run did not make.
OUTPUT_NAMES = ("path.csv", "path.json", "plan.png", "result.json")
# Written last, removed first: a folder with it holds one complete run.
RESULT_NAME = "result.json"
# The files of the run that committed last into a folder (JSON: {"files": [names]}).
MANIFEST_NAME = ".pgpp-run.json"


def out_dir_value(text: str) -> Path:
    """``--out``: a folder path; an empty one would quietly mean the current folder."""
    import argparse

    if not text.strip():
        raise argparse.ArgumentTypeError("must be a folder, got an empty path")
    return Path(text)


@contextlib.contextmanager
def _locked(folders: list[Path]) -> Iterator[None]:
    """Exclusive flocks on ``folders`` (in sorted order, so two runs cannot deadlock)."""
    with contextlib.ExitStack() as stack:
        for folder in sorted({f.resolve() for f in folders}):
            fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
            stack.callback(os.close, fd)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield


def _same_folder(file: Path, folder: Path) -> bool:
    try:
        return file.parent.resolve() == folder.resolve()
    except OSError:
        return False


def _manifest(folder: Path) -> set[str]:
    """Plain file names the last committed run listed for ``folder`` (none if unreadable)."""
    try:
        names = json.loads((folder / MANIFEST_NAME).read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return set()
    if not isinstance(names, list):
        return set()
    # Only plain names, never a path: a manifest can only ever remove files beside it.
    return {n for n in names if isinstance(n, str) and n and n == Path(n).name and n[0] != "."}


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class RunOutputs:
    """The staged files of one run, for ``out`` and/or a ``recording`` file.

    Parameters
    ----------
    out : Path or None
        The folder (created with its parents when missing).
    recording : Path or None
        Where the rerun recording must end up.

    Raises
    ------
    OSError
        ``out`` cannot be created or written: before any planning. (A ``recording`` that
        cannot be written gets no temporary name; the recorder reports it.)
    """

    def __init__(self, out: Path | None, recording: Path | None = None) -> None:
        self.out = out
        self.recording = recording
        self._staging: Path | None = None
        self._recording_tmp: Path | None = None
        self.committed = False
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            self._staging = Path(tempfile.mkdtemp(prefix=".pgpp-staging-", dir=out))
        folder = None if recording is None else recording.parent
        # A target the recorder will refuse anyway (a folder, a missing or read-only folder)
        # gets no temporary name: the recorder then reports it, naming the target.
        if (
            recording is not None
            and folder is not None
            and not recording.is_dir()
            and folder.is_dir()
            and os.access(folder, os.W_OK | os.X_OK)
        ):
            token = secrets.token_hex(4)
            self._recording_tmp = folder / f".{recording.stem}.{token}.partial{recording.suffix}"

    @property
    def recording_target(self) -> Path | None:
        """The temporary name the recorder writes to (renamed at :meth:`commit`)."""
        return self._recording_tmp

    def path(self, name: str) -> Path:
        """Where to write output ``name`` (one of :data:`OUTPUT_NAMES`) for this run."""
        if self._staging is None:
            raise ValueError("RunOutputs: no --out folder")
        if name not in OUTPUT_NAMES:
            raise ValueError(f"RunOutputs: unknown output {name!r}")
        return self._staging / name

    def commit(self) -> None:
        """Move every staged file into place, as one step for any other run or interrupt."""
        folders = [self.out] if self.out is not None else []
        if self._recording_tmp is not None:
            folders.append(self._recording_tmp.parent)
        with signals_held(), _locked(folders):
            recorded = (
                self._recording_tmp is not None
                and self.recording is not None
                and self._recording_tmp.exists()
            )
            if self.out is not None and self._staging is not None:
                made = {p.name for p in self._staging.iterdir() if p.name in OUTPUT_NAMES}
                mine = set(made)
                if (
                    recorded
                    and self.recording is not None
                    and _same_folder(self.recording, self.out)
                ):
                    mine.add(self.recording.name)
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.out / RESULT_NAME)
                for name in sorted((set(OUTPUT_NAMES) | _manifest(self.out)) - mine):
                    with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                        os.unlink(self.out / name)  # a file of an earlier run, not of this one
                for name in sorted(made - {RESULT_NAME}):
                    os.replace(self._staging / name, self.out / name)
            if recorded and self.recording is not None and self._recording_tmp is not None:
                os.replace(self._recording_tmp, self.recording)
            if self.out is not None and self._staging is not None:
                manifest = self._staging / MANIFEST_NAME
                manifest.write_text(json.dumps({"files": sorted(mine)}) + "\n")
                os.replace(manifest, self.out / MANIFEST_NAME)
                if RESULT_NAME in made:
                    os.replace(self._staging / RESULT_NAME, self.out / RESULT_NAME)
                _fsync_dir(self.out)
            self.committed = True
            self._cleanup()

    def drop_recording(self) -> None:
        """Forget the recording (it failed): its partial file is removed, the target kept."""
        if self._recording_tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self._recording_tmp)
        self._recording_tmp = None

    def discard(self) -> None:
        """Remove every staged file: the folder keeps whatever it held before."""
        with signals_held():
            self._cleanup()
            if self._recording_tmp is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self._recording_tmp)

    def _cleanup(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None
