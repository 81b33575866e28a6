"""``adp run`` and ``adp eval``: records, resume, workers, and the export of what they wrote."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from adp.cli import main
from adp.evaluation.records import RunKey
from adp.evaluation.results_file import read_records, recorded_keys


def test_adp_run_prints_the_outcome_and_draws_it(generated_worlds, tmp_path, capsys) -> None:
    img = tmp_path / "run.png"
    rc = main(
        ["run", "--method", "DWA-DDP", "--worlds", str(generated_worlds), "--id", "0",
         "--max-speed", "2.0", "--image", str(img)]
    )  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0
    assert "DWA-DDP world" in out and "score" in out and "planner" in out and "real time" in out
    assert img.stat().st_size > 1000


def test_eval_writes_records_and_resumes(generated_worlds, tmp_path, capsys) -> None:
    out = tmp_path / "r.jsonl"
    args = ["eval", "--method", "DWA", "--worlds", str(generated_worlds), "--ids", "0,1",
            "--max-speed", "2.0", "--runs", "2", "--seed", "10", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    recs = read_records(out)
    assert len(recs) == 4
    assert {(r.world_id, r.seed) for r in recs} == {(0, 10), (0, 11), (1, 10), (1, 11)}
    for r in recs:
        assert r.method == "DWA" and r.max_speed == 2.0 and r.software_version
        assert r.optimal_time_s > 5 and r.planner_us_mean > 0
    # Rerun: nothing new; a wider request runs only the missing runs.
    assert main(args) == 0
    assert len(read_records(out)) == 4
    wider = [a if a != "2" else "3" for a in args]
    assert main(wider) == 0
    assert len(read_records(out)) == 6
    key = RunKey("DWA", str(generated_worlds), 0, 2.0, 12, None, None)
    assert key in recorded_keys(out)
    assert "already in" in capsys.readouterr().err


@pytest.mark.slow
def test_eval_with_two_workers_matches_one(generated_worlds, tmp_path) -> None:
    def run(workers: int) -> list[dict]:
        out = tmp_path / f"w{workers}.jsonl"
        main(["eval", "--method", "MPPI-DDP", "--worlds", str(generated_worlds), "--ids", "0,1",
              "--max-speed", "2.0", "--runs", "1", "--workers", str(workers), "--out", str(out)])  # fmt: skip
        rows = [json.loads(x) for x in out.read_text().splitlines()]
        for r in rows:
            r.pop("planner_us_mean"), r.pop("planner_us_max")
        return sorted(rows, key=lambda r: r["world_id"])

    assert run(1) == run(2)


def test_eval_errors_are_clean(generated_worlds, tmp_path, capsys) -> None:
    out = str(tmp_path / "x.jsonl")
    assert main(["eval", "--method", "Nope", "--worlds", str(generated_worlds), "--out", out]) == 2
    assert "unknown method 'Nope'" in capsys.readouterr().err
    assert main(["eval", "--method", "ADP", "--worlds", str(generated_worlds), "--ids", "0",
                 "--runs", "1", "--out", out]) == 2  # fmt: skip
    assert "needs --policy" in capsys.readouterr().err
    assert main(["eval", "--method", "DWA", "--worlds", str(generated_worlds), "--ids", "99",
                 "--out", out]) == 2  # fmt: skip
    assert "no worlds with ids [99]" in capsys.readouterr().err
    assert main(["eval", "--method", "DWA", "--worlds", str(tmp_path / "none"), "--out", out]) == 2
    assert "not a world directory" in capsys.readouterr().err
    assert not Path(out).exists()
