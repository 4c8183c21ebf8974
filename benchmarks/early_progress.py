"""Can a small motor space move the robot? Random gaits per maturation case and psi.

A clock that moves only on real progress (``devlearn/schedules/gradient.py``) starts only if the
first, small motor spaces hold gaits that travel further than a robot standing in the trolley.
For each case at psi in ``--psis`` and for the ungated space (``none``), ``--n`` random gaits
(uniform in the box, the hill-climber's initial sample) are rolled out; the table gives the fall
rate and the median, 90th percentile and maximum distance (cm) of the gaits that stood, with the
standing robot's drift as the reference line.

``--variants`` runs the same table for the modelling choices the paper leaves open, each against
the shipped model (``base``):

* ``walking-ranges``: the joint ranges of devlearn before this study (narrowed by hand to what a
  walking gait uses) instead of each joint's mechanical range;
* ``symmetric``: a motor-space fraction as an interval of that width centred on the neutral angle
  (``MotorSpace(mode="symmetric")``) instead of shrinking the range towards the neutral angle;
* ``shared-period``: every joint's CPG takes the period of the first joint (one gait cycle)
  instead of a period per joint (the paper's 9 parameters per joint);
* ``pull+`` / ``pull++``: the trolley's target speed Vtarget 0.06 / 0.10 m/s (shipped 0.04);
* ``lead+``: the trolley's gain k = 1 /s (shipped 2; the standing lead Vtarget/k doubles);
* ``wheel-4N`` / ``wheel-16N``: the force limit of the trolley's wheel drive (shipped 8 N);
* ``friction-0.6`` / ``friction-1.5``: the soles' friction coefficient (shipped 1.0);
* ``servo-soft`` / ``servo-stiff``: the servos' position gains x0.5 / x2 (torque limits kept).

The guard for every variant: the standing robot (all joints neutral) travels less than 2 cm in 9 s
(the trolley guides, it does not carry).

    python benchmarks/early_progress.py [--n 200] [--variants base,walking-ranges,...] [--out FILE]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from benchmarks._report import Report
from devlearn import registry
from devlearn.joints import acroban_joints
from devlearn.maturation import MotorSpace, get_case
from devlearn.primitives import PERIOD
from devlearn.seeding import evaluation_seeds

CASES = ("case1", "case2", "case3", "case4")

# devlearn's joint ranges before this study (rad), narrowed by hand to what a walking gait uses
WALKING_RANGES = {
    "pelvis_pitch": (-0.30, 0.30), "pelvis_roll": (-0.25, 0.25), "spine_yaw": (-0.40, 0.40),
    "chest_pitch": (-0.30, 0.30), "chest_roll": (-0.25, 0.25), "hip_roll": (-0.30, 0.30),
    "hip_yaw": (-0.30, 0.30), "hip_pitch": (-0.60, 0.30), "knee": (0.0, 1.20), "ankle_pitch": (-0.40, 0.40),
    "ankle_roll": (-0.25, 0.25),
}


@dataclass
class Variant:
    """A modelling choice: edits of the joint table, of the MJCF, oracle options, the fraction
    mapping and a transform of the sampled parameters."""

    ranges: dict[str, tuple[float, float]] | None = None
    mjcf_edit: Callable[[mujoco.MjSpec], None] | None = None
    oracle_options: dict = field(default_factory=dict)
    mode: str = "scaled"
    params: Callable[[np.ndarray, int], np.ndarray] | None = None


def _shared_period(x: np.ndarray, n_joints: int) -> np.ndarray:
    p = x.reshape(len(x), n_joints, -1).copy()
    p[:, :, PERIOD] = p[:, :1, PERIOD]
    return p.reshape(len(x), -1)


def _soles(friction: float) -> Callable[[mujoco.MjSpec], None]:
    def edit(spec: mujoco.MjSpec) -> None:
        for pair in spec.pairs:
            if "foot" in pair.geomname1 or "foot" in pair.geomname2:
                pair.friction = [friction, friction, *list(pair.friction)[2:]]
    return edit


def _wheel_force(limit: float) -> Callable[[mujoco.MjSpec], None]:
    def edit(spec: mujoco.MjSpec) -> None:
        for a in spec.actuators:
            if a.name == "trolley_drive":
                a.forcerange = [-limit, limit]
    return edit


def _servo_gain(factor: float) -> Callable[[mujoco.MjSpec], None]:
    def edit(spec: mujoco.MjSpec) -> None:
        for a in spec.actuators:
            if a.name != "trolley_drive":
                a.gainprm[0] *= factor
                a.biasprm[1] *= factor
    return edit


VARIANTS: dict[str, Variant] = {
    "base": Variant(),
    "walking-ranges": Variant(ranges=WALKING_RANGES),
    "symmetric": Variant(mode="symmetric"),
    "shared-period": Variant(params=_shared_period),
    "pull+": Variant(oracle_options={"trolley_speed": 0.06}),
    "pull++": Variant(oracle_options={"trolley_speed": 0.10}),
    "lead+": Variant(oracle_options={"trolley_gain": 1.0}),
    "wheel-4N": Variant(mjcf_edit=_wheel_force(4.0)),
    "wheel-16N": Variant(mjcf_edit=_wheel_force(16.0)),
    "friction-0.6": Variant(mjcf_edit=_soles(0.6)),
    "friction-1.5": Variant(mjcf_edit=_soles(1.5)),
    "servo-soft": Variant(mjcf_edit=_servo_gain(0.5)),
    "servo-stiff": Variant(mjcf_edit=_servo_gain(2.0)),
}


def table_text(text: str, mjcf: Path, ranges: dict[str, tuple[float, float]] | None) -> str:
    """A joint-table text with its ``mjcf`` line pointing at ``mjcf`` and, given ``ranges`` (by
    joint name without the ``l_``/``r_`` side), every joint's ``range`` replaced."""
    out, joint = [], None
    for ln in text.splitlines():
        key = ln.split("=")[0].strip()
        if key == "mjcf":
            ln = f'mjcf = "{mjcf}"'
        elif key == "name":
            joint = ln.split('"')[1]
        elif key == "range" and ranges is not None and joint is not None:
            lo, hi = ranges[joint[2:] if joint[:2] in ("l_", "r_") else joint]
            ln = f"range = [{lo}, {hi}]"
        out.append(ln)
    return "\n".join(out) + "\n"


def build(variant: Variant, workdir: Path, tag: str, threads: int):
    """The acroban oracle, or an ``mjcf`` oracle on an edited copy of its table and model."""
    if variant.ranges is None and variant.mjcf_edit is None:
        return registry.oracles.get("acroban")({"threads": threads, **variant.oracle_options})
    table = acroban_joints()
    mjcf = table.mjcf
    if variant.mjcf_edit is not None:
        spec = mujoco.MjSpec.from_file(str(mjcf))
        variant.mjcf_edit(spec)
        mjcf = workdir / f"{tag}.xml"
        mjcf.write_text(spec.to_xml())
    (workdir / f"{tag}.toml").write_text(table_text(table.source.read_text(), mjcf, variant.ranges))
    return registry.oracles.get("mjcf")({"joints": str(workdir / f"{tag}.toml"), "threads": threads,
                                         **variant.oracle_options})


def settings(psis: list[float]) -> list[tuple[str, float]]:
    return [(c, p) for c in CASES for p in psis] + [("none", 0.0)]


def table(oracle, variant: Variant, psis: list[float], n: int) -> tuple[float, list[tuple]]:
    stand = oracle.evaluate(oracle.layout.neutral()[None], evaluation_seeds(0, 0, 1))[0]
    rows = []
    for j, (case, psi) in enumerate(settings(psis)):
        box = MotorSpace(oracle.layout, get_case(case), mode=variant.mode).box(psi)
        x = box.uniform(np.random.default_rng(2000 + j), n)
        if variant.params is not None:
            x = variant.params(x, oracle.layout.n_joints)
        recs = oracle.evaluate(x, evaluation_seeds(1, j, n))
        fell = np.mean([r.status.value != "ok" for r in recs])
        d = np.array([r.fitness for r in recs if r.status.value == "ok"])
        stats = (np.median(d), np.percentile(d, 90), d.max()) if len(d) else (np.nan,) * 3
        rows.append((case if case != "none" else "none", psi, fell, *stats))
        print(f"    {case} psi={psi:g}: done", file=sys.stderr, flush=True)
    return stand.fitness, rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--psis", default="0,1,2,4")
    ap.add_argument("--variants", default="base", help=f"comma-separated, of {', '.join(VARIANTS)}")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--out")
    args = ap.parse_args()
    psis = [float(p) for p in args.psis.split(",")]
    names = [v for v in args.variants.split(",") if v]
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        sys.exit(f"early_progress.py: unknown variants {unknown}; accepted: {', '.join(VARIANTS)}")
    report = Report("early_progress.py")
    say = report.say

    summary = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            v = VARIANTS[name]
            oracle = build(v, Path(tmp), name, args.threads)
            stand, rows = table(oracle, v, psis, args.n)
            say(f"== {name}: {args.n} random gaits per row; standing robot travels {stand * 100:.2f} cm "
                f"({'guard met' if stand < 0.02 else 'GUARD BROKEN: >= 2 cm'})")
            say(f"  {'case':6s} {'psi':>4s} {'falls':>6s} {'median':>7s} {'p90':>7s} {'max':>7s}   (cm, gaits that stood)")
            for case, psi, fell, med, p90, mx in rows:
                say(f"  {case:6s} {psi:4g} {fell:6.1%} {med * 100:7.2f} {p90 * 100:7.2f} {mx * 100:7.2f}")
            summary.append((name, stand, rows))
            say()
    if len(summary) > 1:
        say("summary: max distance (cm) of the random gaits that stood; falls in brackets")
        head = "  ".join(f"{c[:5]}@{p:g}" if c != "none" else "none" for c, p in settings(psis))
        say(f"  {'variant':15s} {'stand':>6s}  {head}")
        for name, stand, rows in summary:
            cells = "  ".join(f"{r[5] * 100:5.1f}({r[2]:.0%})" for r in rows)
            say(f"  {name:15s} {stand * 100:6.2f}  {cells}")
    report.save(args.out)


if __name__ == "__main__":
    main()
