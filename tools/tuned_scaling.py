#!/usr/bin/env python3
"""Where a tuned preset's numbers are scaled from (docs/hulls.md): each bundled *-tuned preset as it is
(`scaling: {hull: lanxin, plant_delta: 0.3}`, from the plant it was tuned on) against a copy scaled from the
model it was told (`scaling: {hull: lanxin}`), on the first N conditions of a hulls campaign (train by
default: the choice is weighed there, not on heldout). Writes the copies and the campaign under OUT, then
prints tools/hullcampaign.py's table.

    python tools/tuned_scaling.py OUT [--campaign hulls-train] [--conditions 80] [--workers 2]
"""

import argparse
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from usv_mav.common.configfiles import resolve  # noqa: E402

KINDS = ("vbac", "pid", "cascade", "adrc")


def told_copy(kind: str, folder: Path) -> Path:
    """The bundled KIND-tuned preset with its numbers stated for the model it was told (the rule before)."""
    src = resolve("controllers", f"{kind}-tuned")
    doc = yaml.safe_load(src.read_text())
    assert doc["scaling"] == {"hull": "lanxin", "plant_delta": 0.3}, doc.get("scaling")
    doc["scaling"] = {"hull": "lanxin"}
    out = folder / f"{kind}-tuned-told.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("--campaign", default="hulls-train")
    ap.add_argument("--conditions", type=int, default=80)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    copies = [str(told_copy(k, a.out)) for k in KINDS]
    ctrls = ",".join([f"{k}-tuned" for k in KINDS] + copies)
    sitl = [sys.executable, "-m", "usv_mav.cli.sitl"]
    subprocess.run([*sitl, "campaign", a.campaign, "--out", str(a.out / "campaign"), "--conditions",
                    str(a.conditions), "--workers", str(a.workers), "--quiet", "--controllers", ctrls], check=True)
    subprocess.run([sys.executable, str(ROOT / "tools" / "hullcampaign.py"), str(a.out / "campaign")], check=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
