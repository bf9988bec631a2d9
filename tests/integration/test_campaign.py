"""Campaigns: strict specs, train/heldout disjoint by construction, rows bit for bit the same whatever the
backend (local pool, Ray) and the number of workers, and a SIGKILLed campaign resumed without a row lost or
duplicated. Small specs (tens of runs, 20 s runs; the calm limit-cycle twin is 100 s)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
import warnings
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from tests.helpers import ENV, SITL, finish
from usv_mav.cli.sitl import main
from usv_mav.experiments.campaign.runner import read_final, read_rows, run_campaign
from usv_mav.experiments.campaign.spec import SEED_RANGES, load_campaign
from usv_mav.experiments.campaign.summary import summarize

SMALL = """\
description: small test campaign
role: {role}
seed: 3
conditions: {n}
base: realistic
controllers: [pid-tuned, cascade-tuned]
vary:
  run.seed: {{int: [{lo}, {hi}]}}
  run.duration_s: {{choice: [20.0]}}
  course_change_deg: {{uniform: [5.0, 90.0], signed: true}}
  vehicle.K_per_s: {{scale: [0.5, 1.5]}}
  plant.rudder_rate_max_deg_s: {{uniform: [10.0, 40.0]}}
  plant.sensor_delay_s: {{uniform: [0.0, 0.05]}}
  run.control_rate_hz: {{choice: [25.0, 50.0]}}
  sea_scale: {{uniform: [0.0, 3.0]}}
"""


def small(tmp_path: Path, n: int = 6, role: str = "train", name: str = "small") -> Path:
    lo, hi = SEED_RANGES.get(role, (0, 100))
    p = tmp_path / f"{name}.yaml"
    p.write_text(SMALL.format(role=role, n=n, lo=lo, hi=hi))
    return p


def _bad(tmp_path, capsys, text: str) -> str:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    assert main(["campaign", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and str(p) in err
    return err


def test_a_bad_spec_stops_with_one_line_naming_file_key_value_and_what_is_allowed(tmp_path, capsys):
    good = small(tmp_path).read_text()
    err = _bad(tmp_path, capsys, good + "colour: blue\n")
    assert "unknown key 'colour'" in err and "allowed: description" in err
    err = _bad(tmp_path, capsys, good.replace("{uniform: [10.0, 40.0]}", "{uniform: [40.0, 10.0]}"))
    assert "vary.plant.rudder_rate_max_deg_s.uniform = [40.0, 10.0]: min > max" in err
    err = _bad(tmp_path, capsys, good.replace("{choice: [25.0, 50.0]}", "{choice: []}"))
    assert "vary.run.control_rate_hz.choice = []: empty" in err
    err = _bad(tmp_path, capsys, good.replace("{uniform: [10.0, 40.0]}", "{uniform: [10.0, 4000.0]}"))
    assert "rudder_rate_max_deg_s = 4000.0: expected a number in [0, 1000]" in err
    err = _bad(tmp_path, capsys, good.replace("plant.sensor_delay_s", "plant.sensor_lag_s"))
    assert "unknown key 'sensor_lag_s' for plant" in err
    err = _bad(tmp_path, capsys, good.replace("controllers: [pid-tuned", "controllers: [pid-tunned"))
    assert "pid-tunned" in err and "expected a .yaml path or one of" in err
    err = _bad(tmp_path, capsys, good.replace("role: train", "role: heldout"))
    assert "a heldout campaign must draw its seeds" in err


def test_train_and_heldout_are_disjoint_by_construction():
    train, held = load_campaign("train"), load_campaign("heldout")
    assert (train.role, held.role) == ("train", "heldout")
    ts = {c.values["run.seed"] for c in train.conditions()}
    hs = {c.values["run.seed"] for c in held.conditions(200)}
    assert max(ts) < 2**30 <= min(hs)
    # the same ranges and keys, another stream: no drawn value of any condition coincides
    tv = {(k, v) for c in train.conditions(200) for k, v in c.values.items() if k != "run.control_rate_hz"}
    hv = {(k, v) for c in held.conditions(200) for k, v in c.values.items() if k != "run.control_rate_hz"}
    assert not tv & hv
    # the bundled sets cover what the issue asks
    keys = {v.key: v for v in held.vary}
    assert keys["course_change_deg"].args == (5.0, 90.0) and keys["course_change_deg"].signed
    assert keys["plant.rudder_rate_max_deg_s"].args == (10.0, 40.0)
    assert keys["plant.rudder_lag_s"].args == (0.05, 0.3) and keys["plant.sensor_delay_s"].args == (0.0, 0.05)
    assert keys["vehicle.K_per_s"].args == keys["vehicle.T_s"].args == (0.5, 1.5)
    assert keys["sea_scale"].args == (0.0, 3.0)  # calm .. strong-realistic's sea on the realistic base
    assert held.n_conditions == 1000


def test_train_corners_is_train_side_and_at_train_s_slow_gear_corner():
    """configs/campaigns/train-corners.yaml (docs/paper-fidelity.md section 12): drawn within train's ranges at
    their slow-steering-gear corner, with train-side seeds, and no value in common with heldout."""
    corners, held, train = load_campaign("train-corners"), load_campaign("heldout"), load_campaign("train")
    assert corners.role == "train" and corners.n_conditions == 160
    conds = corners.conditions()
    assert max(c.values["run.seed"] for c in conds) < 2**30
    rates = {c.values["plant.rudder_rate_max_deg_s"] for c in conds}
    lags = {c.values["plant.rudder_lag_s"] for c in conds}
    assert rates == {10.0, 12.0} and lags == {0.25, 0.3}
    assert {abs(c.values["course_change_deg"]) for c in conds} == {45.0, 90.0}
    lo_hi = {v.key: v.args for v in train.vary if v.dist in ("uniform", "scale")}
    for c in conds:  # inside train's ranges everywhere
        for key, (lo, hi) in lo_hi.items():
            if key in c.values and key != "course_change_deg" and not key.startswith("vehicle."):
                assert lo <= c.values[key] <= hi, key
    hv = {c.values["run.seed"] for c in held.conditions(1000)}
    assert not {c.values["run.seed"] for c in conds} & hv


def test_a_condition_does_not_depend_on_how_many_there_are(tmp_path):
    spec = load_campaign(small(tmp_path, n=6))
    assert spec.conditions(3) == spec.conditions()[:3]
    scen = spec.scenario(spec.condition(0))
    c = spec.condition(0).values
    assert scen.run.edge["target_course_deg"] == c["course_change_deg"]
    assert scen.vehicle.edge["K_per_s"] == 0.4 * c["vehicle.K_per_s"] / 0.4
    assert scen.nominal_vehicle.edge["K_per_s"] == 0.4  # the autopilot keeps the nominal hull
    assert scen.disturbance_spec["mean_deg_s2"] == 1.0 * c["sea_scale"]


def test_rows_are_the_same_bit_for_bit_whatever_the_number_of_workers(tmp_path):
    spec = load_campaign(small(tmp_path, n=6))
    run_campaign(spec, tmp_path / "w1", workers=1, progress=False)
    run_campaign(spec, tmp_path / "w2", workers=2, progress=False, chunk=3)
    a, b = read_final(tmp_path / "w1"), read_final(tmp_path / "w2")
    assert len(a) == 12 and a == b
    assert (tmp_path / "w1" / "runs.parquet").read_bytes() == (tmp_path / "w2" / "runs.parquet").read_bytes()
    s = summarize(a, spec.controllers)
    assert set(s) == {"pid-tuned", "cascade-tuned"}
    assert all(0 < v["itae_ratio_median"] < 100 for v in s.values())
    assert {r["condition"] for r in a} == {f"c{i:06d}" for i in range(6)}
    assert all(r["itae_deg_s2"] > 0 and r["rudder_tv_deg"] > 0 and r["duration_s"] == 20.0 for r in a)


def test_a_resumed_campaign_only_computes_what_is_missing(tmp_path):
    spec = load_campaign(small(tmp_path, n=4))
    first = run_campaign(spec, tmp_path / "o", workers=1, progress=False, n_conditions=2)
    assert first["computed"] == 4
    again = run_campaign(spec, tmp_path / "o", workers=1, progress=False)
    assert again["computed"] == 4 and again["rows"] == 8
    assert run_campaign(spec, tmp_path / "o", workers=1, progress=False)["computed"] == 0
    other = load_campaign(small(tmp_path, n=5, name="other"))
    with pytest.raises(Exception, match="holds rows of another spec"):
        run_campaign(other, tmp_path / "o", workers=1, progress=False)


def _campaign_until_its_first_part(spec_path: Path, out: Path) -> subprocess.Popen:
    """``usv-sitl campaign`` with 2 workers in its own session, returned the moment its first part file lands
    (a few chunks of 10 done, most still to run); its stderr is a pipe."""
    parts = out / "parts"
    proc = subprocess.Popen([*SITL, "campaign", str(spec_path), "--out", str(out), "--workers", "2", "--quiet"],
                            env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and proc.poll() is None:
        if parts.is_dir() and any(p.startswith("part-") for p in os.listdir(parts)):
            break
        time.sleep(0.005)
    if proc.poll() is not None:
        finish(proc)
        raise AssertionError("the campaign finished before it could be stopped")
    return proc


def test_sigkill_halfway_then_resume_loses_nothing_and_duplicates_nothing(tmp_path):
    spec_path = small(tmp_path, n=40)
    total = 80
    ref = tmp_path / "ref"
    run_campaign(load_campaign(spec_path), ref, workers=2, progress=False)
    out = tmp_path / "killed"
    proc = _campaign_until_its_first_part(spec_path, out)
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole process group
    finally:
        finish(proc)
    partial = read_rows(out)
    assert 8 <= len(partial) < total and not (out / "runs.parquet").exists()
    resumed = run_campaign(load_campaign(spec_path), out, workers=2, progress=False)
    assert resumed["computed"] == total - len(partial)
    rows = read_final(out)
    keys = [(r["condition_index"], r["controller_index"]) for r in rows]
    assert len(keys) == len(set(keys)) == total
    assert rows == read_final(ref)
    assert (out / "runs.parquet").read_bytes() == (ref / "runs.parquet").read_bytes()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_halfway_stops_the_pool_writes_what_finished_and_a_resume_completes(tmp_path, sig):
    """SIGTERM (a service manager) and SIGINT (Ctrl-C) stop a pooled campaign the same way: the handler only
    records the signal, the wait loop stops at its next poll, the finished rows are on disk, the workers are
    gone, exit status 130; a resume computes the rest."""
    spec_path = small(tmp_path, n=40)
    total = 80
    out = tmp_path / "stopped"
    proc = _campaign_until_its_first_part(spec_path, out)
    try:
        assert len(_in_group(proc.pid)) >= 3  # the campaign and its two workers
        proc.send_signal(sig)  # to the campaign alone: its workers ignore SIGINT and are the pool's to stop
        _, err = proc.communicate(timeout=60)
        left = _in_group(proc.pid)  # the pool's workers share the campaign's process group
    finally:
        finish(proc)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "usv-sitl: interrupted"
    assert left == []
    partial = read_rows(out)
    assert 8 <= len(partial) < total and not (out / "runs.parquet").exists()
    resumed = run_campaign(load_campaign(spec_path), out, workers=2, progress=False)
    assert resumed["computed"] == total - len(partial) and len(read_final(out)) == total


def _in_group(pgid: int) -> list[int]:
    """Live processes of the process group ``pgid`` (from /proc/PID/stat: state, ppid, pgrp after the name)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                pids.append(int(d.name))
    return pids


def test_the_campaign_command_writes_parquet_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["campaign", str(small(tmp_path, n=3)), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert "| pid-tuned | 3 |" in text and "runs computed" in text
    for f in ("runs.parquet", "summary.json", "summary.md", "ratio_cdf.png", "itae_vs_travel.png", "spec.json"):
        assert (out / f).stat().st_size > 0
    other = tmp_path / "adrc"
    assert main(["campaign", str(small(tmp_path, n=3)), "--out", str(other), "--quiet", "--workers", "1",
                 "--controllers", "adrc-tuned,pid-tuned@realistic"]) == 0
    assert "| adrc-tuned | 3 |" in capsys.readouterr().out
    assert main(["campaign", str(small(tmp_path, n=3)), "--out", str(other), "--quiet"]) == 2  # another spec
    t = pq.read_table(out / "runs.parquet")
    assert t.num_rows == 6 and {"itae_deg_s2", "limit_cycle", "rudder_tv_deg", "vary_sea_scale",
                                "plant_rudder_rate_max_deg_s", "run_seed"} <= set(t.column_names)


def test_ray_gives_the_rows_of_the_local_backend(tmp_path):
    ray = pytest.importorskip("ray")
    spec = load_campaign(small(tmp_path, n=4))
    run_campaign(spec, tmp_path / "local", workers=2, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        run_campaign(spec, tmp_path / "ray", backend="ray", progress=False, chunk=2)
    finally:
        ray.shutdown()
    assert read_final(tmp_path / "ray") == read_final(tmp_path / "local")
    assert (tmp_path / "ray" / "runs.parquet").read_bytes() == (tmp_path / "local" / "runs.parquet").read_bytes()



def test_a_campaign_of_one_controller_has_no_ratio_and_says_so_without_warnings(tmp_path, capsys):
    """One controller has no peer: its ratios are nan (shown as such), its wins 100 %, and numpy and
    matplotlib print nothing (they used to warn about an all-NaN slice and an empty legend)."""
    out = tmp_path / "one"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["campaign", str(small(tmp_path, n=2)), "--out", str(out), "--quiet", "--workers", "1",
                     "--controllers", "pid-tuned"]) == 0
    captured = capsys.readouterr()
    assert "| pid-tuned | 2 | nan | nan | nan | nan | 0.0 % | 100.0 % |" in captured.out and captured.err == ""


def test_the_default_vbac_settles_on_every_slow_gear_corner_of_train(tmp_path):
    """train-corners (160 conditions with steering gears 10-12 deg/s and 0.25-0.3 s lag, told 20 deg/s and 0.1 s):
    the product default limit-cycles in none of their calm twins (it did in 3 before its servo model learnt the
    gear's lag, docs/paper-fidelity.md section 15), and no run ends in a course swing: the three cycles cost an
    ITAE of 36,606-122,238 deg*s^2, a settled 90 deg change on the slowest gear under 10,000."""
    out = tmp_path / "corners"
    assert main(["campaign", "train-corners", "--out", str(out), "--quiet", "--workers", "2",
                 "--controllers", "vbac"]) == 0
    rows = read_final(out)
    assert len(rows) == 160
    assert [r["condition_index"] for r in rows if r["limit_cycle"]] == []
    assert max(r["itae_deg_s2"] for r in rows) < 20_000.0
