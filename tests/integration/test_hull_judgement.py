"""Issue 15's judgement (tools/hulls.py, docs/hulls.md): each bundled hull identified from its own
identification manoeuvre, then every bundled preset, scaled to the identified model with no hand-tuning,
through a 10 deg and a 45 deg course change on the true hull with the boat config's course change. Every run
must pass as a user needs it to: an overshoot under 10 % of the change, no limit cycle, settled (within 5 % of
the change over the last tail). Simulated time only; the runs are deterministic (no noise, no sea)."""

from __future__ import annotations

import pytest

from usv_mav.common.configfiles import available
from usv_mav.experiments import hulls


def test_the_judgement_covers_every_bundled_preset():
    bundled = set(available("controllers"))
    judged = {p.split("@")[0] for p in hulls.PRESETS}
    assert judged == bundled, "a bundled preset is not judged on the bundled hulls (hulls.PRESETS)"


@pytest.mark.parametrize("hull", hulls.HULLS)
def test_every_preset_completes_both_course_changes_on_the_identified_model(hull):
    out = hulls.run_hull(hull)
    fit, true = out["fit"], out["true"]
    assert abs(fit["K_per_s"] / true["K_per_s"] - 1.0) < 0.05 and abs(fit["T_s"] / true["T_s"] - 1.0) < 0.05
    failed = [(r["controller"], r["step_deg"], round(100 * r["overshoot_share"], 1), r["limit_cycle"],
               r["settled"]) for r in out["rows"] if not r["passed"]]
    assert not failed, f"{hull}: (preset, step, overshoot %, limit cycle, settled) that fail: {failed}"
    assert len(out["rows"]) == 2 * len(hulls.PRESETS)
    for r in out["rows"]:
        assert r["overshoot_share"] < hulls.OVERSHOOT_SHARE and not r["limit_cycle"] and r["settled"]
