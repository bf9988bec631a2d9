"""`usv-sitl tune --out` never overwrites a bundled preset without --force, and never replaces better gains by
worse ones without saying so: the entry it would replace is re-run with the same objective and compared."""

from __future__ import annotations

import shutil
import subprocess

import yaml

from tests.helpers import SITL
from usv_mav.common.configfiles import configs_dir

TUNE = [*SITL, "tune", "--controller", "pid-tuned", "--scenario", "weak", "--starts", "1", "--quiet", "--jobs", "1"]


def run(*argv):
    return subprocess.run([*TUNE, *argv], capture_output=True, text=True, timeout=300)


def test_a_bundled_preset_is_not_overwritten_without_force_and_the_refusal_comes_first():
    bundled = configs_dir() / "controllers" / "pid-tuned.yaml"
    before = bundled.read_bytes()
    r = run("--budget", "6", "--out", str(bundled))
    assert r.returncode == 2 and "is a bundled preset" in r.stderr and "--force" in r.stderr
    assert "tuned pid" not in r.stdout  # refused before any search
    assert bundled.read_bytes() == before


def test_worse_gains_are_not_written_over_better_ones_unless_forced_and_then_said(tmp_path):
    mine = tmp_path / "pid-tuned.yaml"
    shutil.copy(configs_dir() / "controllers" / "pid-tuned.yaml", mine)
    kept = mine.read_bytes()
    old_itae = yaml.safe_load(kept)["tuning"]["weak"]["itae_deg_s2"]  # 216.3, found with a budget of 120
    r = run("--budget", "6", "--out", str(mine))
    assert r.returncode == 2, r.stderr
    assert "not written: its weak entry scores" in r.stderr and "better than the" in r.stderr
    scored = float(r.stderr.split("its weak entry scores ")[1].split(" deg")[0])
    assert abs(scored - old_itae) < 0.01 * old_itae  # the kept gains, re-run now: what the file says
    assert mine.read_bytes() == kept
    r = run("--budget", "6", "--out", str(mine), "--force")
    assert r.returncode == 0, r.stderr
    assert "warning: writing WORSE gains" in r.stderr
    assert yaml.safe_load(mine.read_text())["tuning"]["weak"]["itae_deg_s2"] > old_itae
    fresh = tmp_path / "new.yaml"
    r = run("--budget", "6", "--out", str(fresh))  # nothing to replace: written
    assert r.returncode == 0 and fresh.exists() and "wrote" in r.stdout
    # tuned on weak's plant (lanxin, Delta 0.3) told lanxin: the file says so, and is scaled from that plant
    assert yaml.safe_load(fresh.read_text())["scaling"] == {"hull": "lanxin", "plant_delta": 0.3}
