"""`mission sweep` (issue 13, item 4): a grid of runs on worker processes or a Ray cluster.

Every run here is a few simulated seconds (--max-time), so the whole file stays short.
"""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import pytest

from missions.commands import sweep as sw
from missions.commands.cli import mission_main, run_mission_main
from missions.errors import MissionError, UsageError

ROOT = Path(__file__).resolve().parents[1]
LAB = str(ROOT / "missions" / "lab.yaml")


def _sweep(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = mission_main(["sweep", LAB, *args])
    out, err = capsys.readouterr()
    return code, out, err


def _without_wall(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


# ------------------------------------------------------------------ parsing


def test_seeds_ranges_and_lists() -> None:
    assert sw.parse_seeds("1-4") == [1, 2, 3, 4]
    assert sw.parse_seeds("1-3,7,2") == [1, 2, 3, 7]
    assert sw.parse_seeds("0") == [0]
    for bad in ("3-1", "a", "1-", "-2", ""):
        with pytest.raises(UsageError, match="--seeds"):
            sw.parse_seeds(bad)


def test_values_split_at_commas_outside_brackets() -> None:
    assert sw.split_values("0.1,0.2") == ["0.1", "0.2"]
    assert sw.split_values("[1,2],[3, 4],'a,b'") == ["[1,2]", "[3, 4]", "'a,b'"]
    axis = sw.parse_set("colours.floor=[178,172,160],[170,170,170]")
    assert axis.values == ([178, 172, 160], [170, 170, 170]) and axis.path == ("colours", "floor")
    assert sw.parse_set("tasks.0.at=3").path == ("tasks", 0, "at")
    assert sw.parse_set("localization.mismatch=null").values == (None,)


def test_set_path_refuses_what_is_not_there_with_the_argument() -> None:
    data = {"targets": [4, 6, 8], "line_following": {"cruise_speed": 0.18}}
    with pytest.raises(MissionError, match=r"^--set targets\.5=1: targets is a list of 3: .*0\.\.2"):
        sw.set_path(data, ("targets", 5), 1, "--set targets.5=1")
    with pytest.raises(MissionError, match=r"line_following\.cruise_speed is a value \(0\.18\)"):
        sw.set_path(data, ("line_following", "cruise_speed", "x"), 1, "--set line_following.cruise_speed.x=1")
    with pytest.raises(MissionError, match=r"tasks is not in the mission"):
        sw.set_path(data, ("tasks", 0, "at"), 1, "--set tasks.0.at=1")
    sw.set_path(data, ("sim", "lighting", "preset"), "night", "--set sim.lighting.preset=night")  # made
    assert data["sim"] == {"lighting": {"preset": "night"}}


def test_the_grid_is_every_combination_each_one_loaded() -> None:
    sweep = sw.plan(LAB, seeds="1-2", starts="0,3", lighting="neutral,sunny,night",
                    sets=["line_following.cruise_speed=0.14,0.18"])
    assert [a.name for a in sweep.axes] == ["start", "lighting", "line_following.cruise_speed"]
    assert len(sweep.combinations) == 12 and len(sweep.tasks()) == 24
    assert sweep.swept(23) == {"run": 23, "seed": 2, "start": 3, "lighting": "night",
                               "line_following.cruise_speed": 0.18}
    assert len(sw.plan(LAB, starts="all").combinations) == 12  # lab.yaml's 12 offices


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize("args, message", [
    (["--set", "line_following.cruise_sped=0.2"],
     "--set line_following.cruise_sped=0.2: line_following.cruise_sped: unknown field (expected one of: "),
    (["--set", "line_following.cruise_speed=0.2,-1"],
     "--set line_following.cruise_speed=-1: line_following.cruise_speed: Input should be greater than 0"),
    (["--set", "line_following.cruise_speed"], "--set line_following.cruise_speed: expected key.path=value"),
    (["--set", "line_following.cruise_speed=[1,2"], ("--set line_following.cruise_speed=[1,2: the value '[1,2' "
     "is not YAML")),
    (["--lighting", "sunny,dusk"], "--lighting dusk: sim.lighting.preset: Input should be 'neutral'"),
    (["--starts", "0,15"], "--starts 15: map.start_before: office 15 is not on the map"),
    (["--starts", "all", "--set", "map.start_before=1"], "--starts and --set map.start_before set the same"),
    (["--set", "sim.world.corner_radius_m=2"], ("--set sim.world.corner_radius_m=2: sim.world.corner_radius_m: "
     "expected corner_radius_m <= 1.5")),
    (["--workers", "0"], "--workers 0: expected 1 or more"),
])
def test_bad_options_are_located_errors_naming_the_option(capsys: pytest.CaptureFixture[str], args: list[str],
                                                          message: str) -> None:
    code, out, err = _sweep(capsys, "--max-time", "1", "--quiet", *args)
    assert code == 2
    assert err.startswith(f"mission: error: {message}"), err
    assert "did you mean 'cruise_speed'" in err or "cruise_sped" not in args[1]
    assert out == ""


def test_the_files_own_errors_keep_their_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(Path(LAB).read_text().replace("cruise_speed: 0.26", "cruise_speed: fast"))
    assert mission_main(["sweep", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:" in err and "line_following.cruise_speed" in err


# ------------------------------------------------------------------ runs


def test_a_grid_on_two_workers_rows_table_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_csv = tmp_path / "r.csv"
    code, out, err = _sweep(capsys, "--seeds", "1-2", "--set", "line_following.cruise_speed=0.14,0.22",
                            "--max-time", "4", "--workers", "2", "--out", str(out_csv), "--plot")
    assert code == 0, err
    rows = list(csv.DictReader(out_csv.open()))
    assert len(rows) == 4
    assert [(r["run"], r["seed"], r["line_following.cruise_speed"]) for r in rows] == [
        ("0", "1", "0.14"), ("1", "2", "0.14"), ("2", "1", "0.22"), ("3", "2", "0.22")]
    for r in rows:  # the run summary's fields, lists as JSON
        assert r["outcome"] == "failed" and r["reason"] == "--max-time of 4 s reached"
        assert json.loads(r["targets"]) == [4, 6, 8] and r["exact"] == "False"
    assert "line_following.cruise_speed" in out and "exact" in out and "offices to localize, median" in out
    table = out.split("\n\n")[0].splitlines()
    assert table[2].split()[:2] == ["0.14", "2"] and table[3].split()[:2] == ["0.22", "2"]
    assert (tmp_path / "r.png").stat().st_size > 1000
    assert "sweep [" in err and "4/4 runs" in err and f"wrote {out_csv} (4 rows)" in err


def test_a_sweep_row_is_the_run_mission_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_json = tmp_path / "r.json"
    code, _, err = _sweep(capsys, "--seeds", "3", "--starts", "5", "--lighting", "cloudy", "--max-time", "6",
                          "--workers", "1", "--out", str(out_json), "--quiet")
    assert code == 0, err
    [row] = json.loads(out_json.read_text())
    assert (row["seed"], row["start"], row["lighting"]) == (3, 5, "cloudy")
    mission = tmp_path / "same.yaml"  # the same settings, written into a file
    text = Path(LAB).read_text().replace("start_before: 0", "start_before: 5")
    text = text[:text.index("  lighting:")] + "  lighting: {preset: cloudy}\n" + text[text.index("  noise_sigma:"):]
    mission.write_text(text)
    assert run_mission_main([str(mission), "--sim", "--seed", "3", "--max-time", "6", "--no-log", "--json",
                             "--quiet"]) == 1
    single = json.loads(capsys.readouterr().out)
    assert _without_wall([{k: row[k] for k in single}]) == _without_wall([single])
    assert row["stopped_at_end"] is True and row["within_limits"] is True


def test_one_run_per_mission_error_stops_nothing_else(monkeypatch: pytest.MonkeyPatch) -> None:
    """An unexpected exception in one run is that run's error row; the others still run."""
    real = sw.run_one

    def flaky(mission, seed, **kw):
        if seed == 2:
            raise RuntimeError("boom")
        return real(mission, seed, **kw)

    monkeypatch.setattr(sw, "run_one", flaky)
    rows = sw.run_sweep(sw.plan(LAB, seeds="1-2", max_time_s=1.0), workers=1)
    assert rows[0]["outcome"] == "failed" and rows[1] == {"run": 1, "seed": 2, "outcome": "error",
                                                          "reason": "RuntimeError: boom"}


# ------------------------------------------------------------------ Ray


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="Ray is not installed (extra: cluster)")
def test_on_a_real_local_ray_instance(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Two sweeps on one local Ray instance (2 CPUs): the same rows as the process pool's."""
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="WARNING")
    try:
        results = {}
        for name, extra in (("ray", ["--ray", "local"]), ("ray-grid", ["--ray", "auto", "--starts", "0,7"])):
            out = tmp_path / f"{name}.json"
            code, _, err = _sweep(capsys, "--seeds", "1-2", "--max-time", "2", "--out", str(out), "--quiet", *extra)
            assert code == 0, err
            results[name] = json.loads(out.read_text())
        assert ray.is_initialized()  # the sweep used the instance it found, and left it running
    finally:
        ray.shutdown()
    out = tmp_path / "pool.json"
    code, _, err = _sweep(capsys, "--seeds", "1-2", "--max-time", "2", "--out", str(out), "--quiet",
                          "--workers", "2", "--starts", "0,7")
    assert code == 0, err
    assert len(results["ray"]) == 2 and len(results["ray-grid"]) == 4
    assert _without_wall(results["ray-grid"]) == _without_wall(json.loads(out.read_text()))
    assert _without_wall(results["ray"]) == [{k: v for k, v in r.items() if k != "start"}
                                             for r in _without_wall(json.loads(out.read_text()))[:2]]


def test_ray_missing_says_which_extra(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("no ray")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    code, _, err = _sweep(capsys, "--max-time", "1", "--quiet", "--ray", "local")
    assert code == 1 and "pip install 'mission-runner[cluster]'" in err


# ------------------------------------------------------------------ tasks with their own runner


def probe(mission, seed, *, world=None, max_time_s=None) -> dict:
    """A runner of the kind the benchmark suite gives its tasks: a measurement of its own on the same run."""
    row = sw.run_one(mission, seed, world=world, max_time_s=max_time_s)
    return {"seed": seed, "sim_time_s": row["sim_time_s"], "world_id": id(world), "faults": mission.spec.sim.faults
            is not None and bool(mission.spec.sim.faults.camera_dropouts)}


def test_a_task_names_its_own_runner_and_runs_that_share_a_world_share_it() -> None:
    """Task.runner (benchmarks/run.py's laps, lap ratio and fault runs): run instead of run_one, with
    its arguments; tasks that differ only in sim.faults get the same world; a bad runner is that
    task's error row, as any exception in a run."""
    import yaml

    data = yaml.safe_load(Path(LAB).read_text())
    plain = yaml.safe_dump(data, sort_keys=False)
    data["sim"]["faults"] = {"camera_dropouts": [{"at_s": 0.5, "duration_s": 0.5}]}
    faulty = yaml.safe_dump(data, sort_keys=False)
    assert sw.world_text(faulty) == sw.world_text(plain) == plain
    runner = f"{__name__}:probe"
    tasks = [sw.Task(0, plain, LAB, 1, 1.0, runner), sw.Task(1, faulty, LAB, 2, 1.0, runner),
             sw.Task(2, plain, LAB, 1, 1.0), sw.Task(3, plain, LAB, 1, 1.0, f"{__name__}:no_such_runner")]
    seen = []
    results = sw.execute(tasks, workers=1, on_result=seen.append)
    assert [r["index"] for r in results] == [0, 1, 2, 3] and len(seen) == 4
    a, b, c, bad = (r["row"] for r in results)
    assert (a["seed"], a["faults"], b["seed"], b["faults"]) == (1, False, 2, True)
    assert a["world_id"] == b["world_id"]  # one world for both
    assert c["outcome"] == "failed" and c["sim_time_s"] == a["sim_time_s"]  # run_one's own row, the same run
    assert bad["outcome"] == "error" and "no_such_runner" in bad["reason"]
