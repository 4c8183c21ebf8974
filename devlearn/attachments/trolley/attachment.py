"""The ``[trolley]`` section of a joint table: its keys, the sensors it adds and the rig it binds.

Keys, all required: ``actuator`` (the velocity servo of the driven wheels, along x),
``front_site`` (W, the front wheel point), ``follow_body`` (the body whose CoM the trolley keeps
its distance to, paper IV-A3) and ``grip_sites`` (where the hands hold the handle; each needs an
equality constraint attaching a hand there, and gets a force sensor).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ...registry import attachments
from ...tasks.base import ModelBuild, ModelFacts, TaskScorer, need
from ..base import Attachment
from .hooks import TrolleyRig
from .options import TrolleyOptions


@attachments.register("trolley")
class TrolleyAttachment(Attachment):
    """The paper's motorised trolley (IV-A3): a one-way P-controlled walker the robot holds."""

    name = "trolley"
    keys = ("actuator", "front_site", "follow_body", "grip_sites")
    Options = TrolleyOptions

    @classmethod
    def report_section(cls, doc: Any, data: Any, figdir: Path) -> dict[str, Path]:
        from .report import section

        return section(doc, data, figdir)

    @classmethod
    def outcome_lines(cls, metrics: Mapping[str, Any]) -> list[str]:
        from .report import outcome_lines

        return outcome_lines(metrics)

    def add_sensors(self, build: ModelBuild) -> None:
        from mujoco import mjtObj as _O
        from mujoco import mjtSensor as _S

        s = self.section
        build.actuator(s["actuator"], self.where)
        build.site(s["front_site"], self.where)
        build.body(s["follow_body"], self.where)
        for g in s["grip_sites"]:
            build.site(g, f"{self.where} grip_sites")
        self._com = build.sensor("com", _S.mjSENS_SUBTREECOM, _O.mjOBJ_BODY, build.root)
        self._front = build.sensor("front", _S.mjSENS_FRAMEPOS, _O.mjOBJ_SITE, s["front_site"])
        # objtype body: the body's centre of mass (xbody would be its frame origin)
        self._follow = build.sensor("follow", _S.mjSENS_FRAMEPOS, _O.mjOBJ_BODY, s["follow_body"])
        self._grips = [build.sensor(f"grip_{g}", _S.mjSENS_FORCE, _O.mjOBJ_SITE, g) for g in s["grip_sites"]]

    def bind(self, facts: ModelFacts, options: Any, task: TaskScorer) -> TrolleyRig:
        from mujoco import mjtObj as _O

        model = facts.model
        assert isinstance(options, TrolleyOptions)
        grip_eqs = []
        for g in self.section["grip_sites"]:
            sid = model.site(g).id
            eqs = tuple(int(e) for e in range(model.neq) if model.eq_objtype[e] == int(_O.mjOBJ_SITE)
                        and sid in (model.eq_obj1id[e], model.eq_obj2id[e]))
            need(bool(eqs), self.where, f"no equality constraint attaches a hand to grip site {g!r}")
            grip_eqs.append(eqs)
        act = model.actuator(self.section["actuator"]).id
        return TrolleyRig(
            actuator=act, front=facts.adr(self._front), follow=facts.adr(self._follow),
            grips=tuple(facts.adr(n) for n in self._grips), grip_equalities=tuple(grip_eqs),
            drive=options.trolley_params(facts.control_rate), release=options.grip_params(),
            robot_weight=facts.robot_weight, last_step=facts.end_step, com=facts.adr(self._com),
            timestep=facts.timestep, withdrawal=options.withdraw_params(),
            drive_prm=tuple(tuple(float(v) for v in f[act])
                            for f in (model.actuator_gainprm, model.actuator_biasprm)),  # type: ignore[arg-type]
        )
