"""Result files: atomic writes, JSON with package/schema versions, CSV tables, npz arrays.

Every output goes to a temporary file in the target folder and is renamed into place, so
an interrupted or failed run never leaves a half-written file. :class:`OutputDir` stages a
whole set of outputs in a hidden folder and moves them in only when all were written.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from scraperflow import SCHEMA_VERSION, __version__


def version_block() -> dict[str, Any]:
    """The header every JSON output carries."""
    return {"package": "scraperflow", "package_version": __version__, "schema_version": SCHEMA_VERSION}


def _jsonable(obj: Any) -> Any:
    if is_dataclass(obj) and not isinstance(obj, type):
        return _jsonable(asdict(obj))
    if hasattr(obj, "model_dump"):
        return _jsonable(obj.model_dump())
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp creates 0600; outputs are ordinary files
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_text(path: str | Path, text: str) -> Path:
    """Write text atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(path: str | Path, payload: dict[str, Any]) -> Path:
    """Write ``payload`` as JSON with the version block first; NaN/inf become null."""
    doc = {**version_block(), **_jsonable(payload)}
    return write_text(path, json.dumps(doc, indent=2, allow_nan=False) + "\n")


def write_csv(path: str | Path, frame, *, header_comment: str | None = None) -> Path:
    """Write a pandas DataFrame as CSV atomically.

    The file starts with ``#`` comment lines: the package and schema versions, then
    ``header_comment`` (read back with ``pandas.read_csv(path, comment="#")``).
    """
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(f"# scraperflow {__version__}; schema_version {SCHEMA_VERSION}\n")
            if header_comment:
                for line in header_comment.splitlines():
                    fh.write(f"# {line}\n")
            frame.to_csv(fh, index=False, float_format="%.10g")
    return Path(path)


def write_npz(path: str | Path, **arrays: Any) -> Path:
    """Write compressed numpy arrays atomically, with ``schema_version``/``package_version``."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(
                fh, schema_version=np.int64(SCHEMA_VERSION), package_version=np.str_(__version__), **arrays
            )
    return Path(path)


class OutputDir:
    """Stage outputs in a hidden sibling folder and publish them together.

    Use as a context manager: files are written into :attr:`path` (the staging folder);
    on success each is moved into the target folder (replacing older files of the same
    name); on an exception the staging folder is removed and the target is left untouched.
    """

    def __init__(self, target: str | Path):
        self.target = Path(target)
        self.path: Path | None = None

    def __enter__(self) -> "OutputDir":
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.staging.", dir=self.target.parent))
        return self

    def file(self, name: str) -> Path:
        assert self.path is not None
        return self.path / name

    def __exit__(self, exc_type, exc, tb) -> None:
        assert self.path is not None
        try:
            if exc_type is None:
                self.target.mkdir(parents=True, exist_ok=True)
                for item in sorted(self.path.iterdir()):
                    dest = self.target / item.name
                    if dest.is_dir() and not dest.is_symlink():
                        shutil.rmtree(dest)
                    os.replace(item, dest)
        finally:
            shutil.rmtree(self.path, ignore_errors=True)
