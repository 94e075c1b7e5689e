"""Where a campaign's rows live.

Layout of a campaign directory::

    campaign.json   the spec and its key (hash of everything a row depends on)
    runs.jsonl      one JSON row per finished run, appended (and fsynced) as runs finish
    runs.csv        the table, sorted by run, without the timing columns (rewritten at the
                    end of every call; identical for a seed whatever the backend)
    timing.jsonl    one line per call: runs computed, wall time, backend

A run is finished when its row is in ``runs.jsonl``; a row cut short by a kill (the last
line) is ignored and the run computed again.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..errors import BadInput
from ..io import ensure_dir, to_jsonable, write_csv, write_json
from .campaign import LEADING_COLUMNS, SAMPLE_PREFIX, TIMING_COLUMNS, CampaignSpec

#: columns of the JSON rows left out of ``runs.csv``
_NOT_IN_TABLE = (*TIMING_COLUMNS, "traceback")


class CampaignStore:
    """The files of one campaign directory (module docstring)."""

    def __init__(self, directory: Path, key: str):
        self.directory = directory
        self.key = key
        self.rows_file = directory / "runs.jsonl"

    @classmethod
    def open(cls, out: str | Path, spec: CampaignSpec, key: str) -> CampaignStore:
        """Open (or create) a campaign directory for ``spec``.

        Raises
        ------
        BadInput
            (a ``ValueError``) when the directory holds a different campaign (another key)
            or an unreadable header, naming the file.
        """
        directory = ensure_dir(out)
        header = directory / "campaign.json"
        if header.is_file():
            try:
                doc = json.loads(header.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise BadInput(f"{header}: unreadable campaign header ({exc})") from exc
            if doc.get("key") != key:
                raise BadInput(
                    f"{header}: this directory holds a different campaign (scenario "
                    f"{doc.get('spec', {}).get('scenario')}, case {doc.get('spec', {}).get('case')}"
                    f", seed {doc.get('spec', {}).get('seed')}, gains "
                    f"{doc.get('spec', {}).get('gains')} or other inputs differ); use another "
                    "--out directory"
                )
            runs = max(int(doc.get("spec", {}).get("runs", 0)), spec.runs)
        else:
            runs = spec.runs
        write_json({"key": key, "spec": {**asdict(spec), "runs": runs}}, header)
        return cls(directory, key)

    def rows(self) -> dict[int, dict[str, Any]]:
        """Finished rows by run index (a later row of the same run replaces an earlier)."""
        out: dict[int, dict[str, Any]] = {}
        if not self.rows_file.is_file():
            return out
        with self.rows_file.open(encoding="utf-8") as fh:
            for line in fh:
                if not line.endswith("\n"):
                    break  # cut short by a kill: the run is computed again
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(row, dict) and isinstance(row.get("run"), int):
                    out[row["run"]] = row
        return out

    def append(self, row: dict[str, Any]) -> None:
        """Append one row and force it to disk."""
        text = json.dumps(to_jsonable(row), sort_keys=True) + "\n"
        with self.rows_file.open("a", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())

    def write_tables(self, rows: list[dict[str, Any]]) -> Path | None:
        """Write ``runs.csv`` (rows sorted by run, timing columns left out)."""
        if not rows:
            return None
        rows = sorted(rows, key=lambda r: r["run"])
        keys = {k for r in rows for k in r if k not in _NOT_IN_TABLE}
        sample = sorted(k for k in keys if k.startswith(SAMPLE_PREFIX))
        lead = [c for c in LEADING_COLUMNS if c in keys]
        rest = sorted(keys - set(lead) - set(sample))
        return write_csv(rows, self.directory / "runs.csv", lead + sample + rest)

    def record_timing(self, computed: int, wall_time_s: float, backend: str) -> None:
        """Append one line to ``timing.jsonl``."""
        line = {
            "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "computed": computed,
            "wall_time_s": wall_time_s,
            "runs_per_minute": 60.0 * computed / wall_time_s if computed and wall_time_s else None,
            "backend": backend,
        }
        with (self.directory / "timing.jsonl").open("a", encoding="utf-8") as fh:
            fh.write(json.dumps(line) + "\n")
