"""Campaign results: one row per run, in Parquet part files written as runs finish.

A results folder holds ``campaign.toml`` (the campaign file as it was run), ``meta.json``
(its SHA-256, the sample count, the commands that wrote it) and ``runs/part-NNNNN.parquet``.
Each part is written whole (to a temporary name, then renamed), so an interrupted campaign
loses at most the runs in progress, and ``--resume`` skips every run already in a part.

Columns: run_id, sample, scenario, status ("pass", "fail", "error"), passed, known_failure,
error (the traceback of a run that raised), wall_time_s, sim_time_s, worker, one column per
sampled parameter (``robot.X``, ``plant.X``, ``imu_seed``), the disturbance figures
(push_count, push_peak_force_n, push_total_impulse_n_s), failed (labels of the failed
criteria), and the lists ``criteria`` (label, metric, value, unit, op, threshold, passed,
error), ``figures`` (label, metric, value, unit, error) and ``pushes`` (t_s, fx_n, fy_n,
duration_s).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from wheelleg.campaign.spec import Campaign
from wheelleg.sim.scenario import PLANT_KEYS

RUNS_DIR = "runs"
CAMPAIGN_FILE = "campaign.toml"
META_FILE = "meta.json"
#: Columns that differ between two executions of the same run (everything else must not).
VOLATILE_COLUMNS = ("wall_time_s", "worker")

_CRITERION = pa.struct(
    [("label", pa.string()), ("metric", pa.string()), ("value", pa.float64()), ("unit", pa.string()), ("op", pa.string()),
     ("threshold", pa.float64()), ("passed", pa.bool_()), ("error", pa.string())]
)  # fmt: skip
_FIGURE = pa.struct(
    [("label", pa.string()), ("metric", pa.string()), ("value", pa.float64()), ("unit", pa.string()), ("error", pa.string())]
)
_PUSH = pa.struct([("t_s", pa.float64()), ("fx_n", pa.float64()), ("fy_n", pa.float64()), ("duration_s", pa.float64())])
_TYPES = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}


def schema(campaign: Campaign) -> pa.Schema:
    fields = [
        ("run_id", pa.string()), ("sample", pa.int64()), ("scenario", pa.string()), ("status", pa.string()),
        ("passed", pa.bool_()), ("known_failure", pa.string()), ("error", pa.string()), ("wall_time_s", pa.float64()),
        ("sim_time_s", pa.float64()), ("worker", pa.string()),
    ]  # fmt: skip
    for p in campaign.parameters:
        if p.startswith("plant."):
            kind = PLANT_KEYS[p.split(".", 1)[1].split("[", 1)[0]].kind  # a vector key's element: "X[i]"
            fields.append((p, pa.float64() if kind is tuple else _TYPES[kind]))
        elif p == "imu_seed":
            fields.append((p, pa.int64()))
        else:
            fields.append((p, pa.float64()))
    fields += [("push_count", pa.float64()), ("push_peak_force_n", pa.float64()), ("push_total_impulse_n_s", pa.float64())]
    fields += [("failed", pa.string()), ("criteria", pa.list_(_CRITERION)), ("figures", pa.list_(_FIGURE)), ("pushes", pa.list_(_PUSH))]
    return pa.schema(fields)


def run_id(scenario: str, sample: int) -> str:
    return f"{scenario}/{sample}"


class ResultsDir:
    """Where a campaign writes (and a report reads) its runs."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    @property
    def runs_dir(self) -> Path:
        return self.path / RUNS_DIR

    def exists(self) -> bool:
        return (self.path / META_FILE).is_file()

    def meta(self) -> dict[str, Any]:
        return json.loads((self.path / META_FILE).read_text())

    def start(self, campaign: Campaign, samples: int, command: str, resume: bool) -> None:
        """Create (or, resuming, check) the folder for `campaign`."""
        digest = hashlib.sha256(campaign.text.encode()).hexdigest()
        if resume and self.exists():
            meta = self.meta()
            if meta["campaign_sha256"] != digest:
                raise ValueError(
                    f"{self.path}: written by another campaign file (its copy is {self.path / CAMPAIGN_FILE}); resume it with that file or use another --out"
                )
            meta["samples"] = max(meta["samples"], samples)
            meta["commands"].append(command)
        else:
            if self.path.exists() and any(self.path.iterdir()):
                raise ValueError(f"{self.path} is not empty: --resume continues the campaign written there, or choose another --out")
            meta = {"campaign": str(campaign.path), "campaign_sha256": digest, "samples": samples, "commands": [command]}
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        (self.path / CAMPAIGN_FILE).write_text(campaign.text)
        _atomic_write(self.path / META_FILE, (json.dumps(meta, indent=1) + "\n").encode())

    def done(self) -> set[str]:
        """run_ids already written."""
        if not self.runs_dir.is_dir():
            return set()
        ids: set[str] = set()
        for part in sorted(self.runs_dir.glob("part-*.parquet")):
            ids.update(pq.read_table(part, columns=["run_id"]).column("run_id").to_pylist())
        return ids

    def write_part(self, rows: list[dict[str, Any]], sch: pa.Schema) -> Path | None:
        if not rows:
            return None
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        n = len(list(self.runs_dir.glob("part-*.parquet")))
        path = self.runs_dir / f"part-{n:05d}.parquet"
        while path.exists():
            n += 1
            path = self.runs_dir / f"part-{n:05d}.parquet"
        table = pa.Table.from_pylist(rows, schema=sch)
        tmp = path.with_suffix(".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, path)
        return path

    def read(self) -> pa.Table:
        """Every run written, sorted by scenario and sample."""
        parts = sorted(self.runs_dir.glob("part-*.parquet"))
        if not parts:
            raise FileNotFoundError(f"{self.path}: no runs written yet ({self.runs_dir}/part-*.parquet)")
        table = pa.concat_tables([pq.read_table(p) for p in parts], promote_options="default")
        return table.sort_by([("scenario", "ascending"), ("sample", "ascending")])


def compare(a: ResultsDir, b: ResultsDir) -> list[str]:
    """The differences between two executions of a campaign, one line each (empty: the same runs, row for
    row, except VOLATILE_COLUMNS)."""

    def rows(d: ResultsDir) -> dict[str, dict[str, Any]]:
        return {r["run_id"]: {k: v for k, v in r.items() if k not in VOLATILE_COLUMNS} for r in d.read().to_pylist()}

    ra, rb = rows(a), rows(b)
    out = [f"{k}: only in {a.path}" for k in sorted(set(ra) - set(rb))]
    out += [f"{k}: only in {b.path}" for k in sorted(set(rb) - set(ra))]
    for k in sorted(set(ra) & set(rb)):
        cols = [c for c in ra[k] if ra[k][c] != rb[k].get(c)]
        if cols:
            out.append(f"{k}: {', '.join(cols)} differ")
    return out


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
