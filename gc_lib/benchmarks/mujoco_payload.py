"""Hopper and Walker carrying a payload, with a joint failure (gymnasium MuJoCo v5).

The paper used the PyBullet versions of Hopper and Walker; these are gymnasium's MuJoCo
``Hopper-v5`` and ``Walker2d-v5``. "We mount a simulated payload of sizes 0.75 and 0.5 on the
Hopper and Walker" does not say what "size" measures; here the payload is a sphere of radius
0.1 m fixed 0.1 m above the top of the torso whose mass is ``size`` times the torso's (Hopper
0.75 → 2.75 kg, Walker 0.5 → 1.83 kg): a top-heavy robot. It is built into the MJCF model and
passed through ``xml_file``.

Scenario (genes, in order): the stock reset noise of the initial state (``nq + nv`` draws of
``uniform(-0.005, 0.005)``: 12 for Hopper, 18 for Walker), then the failure: step
``integers(0, 1000)``, joint (Hopper: thigh, leg, foot; Walker: the same for the right then the
left leg) and severity ``uniform(0.75, 1.0)``: from the failure step on, that joint's torque
limit is ``severity`` of nominal (its action magnitude is capped).

Failure: the payload touches the ground (``payload_on_ground``). The stock "unhealthy"
termination is off (falling over is what drops the payload). Surviving ``max_episode_steps``
(1000, the stock time limit) with the payload up is success (``survived``).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

# Headless rendering (rgb_array) needs an offscreen OpenGL backend, chosen before mujoco loads:
# EGL unless the user picked one (MUJOCO_GL=osmesa ...) or there is a display for GLFW.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

import mujoco
import numpy as np
from gymnasium.envs.mujoco.hopper_v5 import HopperEnv
from gymnasium.envs.mujoco.walker2d_v5 import Walker2dEnv

from gc_lib.benchmarks.scenario_env import ActuatorFailure, ScenarioMixin

PAYLOAD_RADIUS = 0.1
PAYLOAD_CLEARANCE = 0.1
FAILURE_STEP_RANGE = (0, 1000)
SEVERITY_RANGE = (0.75, 1.0)
DEFAULT_MAX_EPISODE_STEPS = 1000


def _torso_mass(xml: str) -> float:
    model = mujoco.MjModel.from_xml_string(xml)
    return float(model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")])


def payload_model(stock_xml: Path, size: float) -> Path:
    """The stock MJCF with a payload sphere on the torso (mass ``size`` × torso mass).

    Written once per (model, size) into the temp dir; the path is what ``xml_file`` takes.

    Args:
        stock_xml: the stock model's MJCF file (its body ``torso`` carries the payload).
        size: the payload's mass as a multiple of the torso's.
    """
    text = stock_xml.read_text()
    root = ET.fromstring(text)
    torso = root.find(".//body[@name='torso']")
    if torso is None:
        raise ValueError(f"{stock_xml} has no body named 'torso'")
    torso_geom = torso.find("geom")
    half_length = float(torso_geom.get("size").split()[1])
    radius = float(torso_geom.get("size").split()[0])
    mass = size * _torso_mass(text)
    top = half_length + radius
    payload = ET.SubElement(
        torso, "body", {"name": "payload", "pos": f"0 0 {top + PAYLOAD_CLEARANCE + PAYLOAD_RADIUS}"}
    )
    ET.SubElement(
        payload,
        "geom",
        {
            "name": "payload_geom",
            "type": "sphere",
            "size": f"{PAYLOAD_RADIUS}",
            "mass": f"{mass:.6f}",
            "rgba": "0.9 0.2 0.2 1",
        },
    )
    ET.SubElement(
        payload,
        "geom",
        {
            "name": "payload_mast",
            "type": "capsule",
            "fromto": f"0 0 {-(PAYLOAD_CLEARANCE + PAYLOAD_RADIUS)} 0 0 0",
            "size": "0.02",
            "mass": "0.01",
            "contype": "0",
            "conaffinity": "0",
        },
    )
    out_text = ET.tostring(root, encoding="unicode")
    digest = hashlib.sha1(out_text.encode()).hexdigest()[:12]
    # a folder name that is no Python identifier: a folder called ``gcurriculum`` in the
    # temporary directory would be imported by ``python -m gcurriculum`` started there
    folder = Path(tempfile.gettempdir()) / "gcurriculum-models"
    path = folder / f"{stock_xml.stem}_payload_{digest}.xml"
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")  # a name of its own per writing process
        tmp.write_text(out_text)
        tmp.replace(path)
    return path


def _stock_xml(name: str) -> Path:
    import gymnasium.envs.mujoco as mujoco_envs  # here: MuJoCo loads only for its benchmarks

    return Path(mujoco_envs.__file__).parent / "assets" / name


class _PayloadMixin(ScenarioMixin):
    """Payload contact, joint failure and outcomes shared by Hopper and Walker."""

    SUCCESS_OUTCOMES = frozenset({"survived"})
    BUDGET_OUTCOME = "survived"
    JOINTS: tuple[str, ...] = ()
    STOCK_XML = ""
    PAYLOAD_SIZE = 0.0

    def __init__(
        self,
        render_mode: str | None = None,
        max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
        **kwargs: Any,
    ) -> None:
        xml = payload_model(_stock_xml(self.STOCK_XML), self.PAYLOAD_SIZE)
        super().__init__(  # the stock MuJoCo env, next in the MRO
            xml_file=str(xml),
            render_mode=render_mode,
            terminate_when_unhealthy=False,
            **kwargs,
        )
        self._init_scenario(max_episode_steps)
        self.failure = ActuatorFailure(step=0, index=0, severity=1.0)
        self._torso_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "torso")
        self._payload_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "payload_geom")
        self._floor_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "floor")

    def body_weight(self) -> float:
        return float(self.model.body_mass.sum() * abs(self.model.opt.gravity[2]))

    def _apply_force(self, force: np.ndarray) -> None:
        self.data.xfrc_applied[self._torso_body, 0] = force[0]  # forward (x)
        self.data.xfrc_applied[self._torso_body, 2] = force[1]  # up (z)

    def _clear_force(self) -> None:
        self.data.xfrc_applied[self._torso_body, :] = 0.0

    def payload_on_ground(self) -> bool:
        data = self.data
        for i in range(data.ncon):
            contact = data.contact[i]
            if {int(contact.geom1), int(contact.geom2)} == {self._payload_geom, self._floor_geom}:
                return True
        return False

    def _draw_extra_scenario(self) -> dict[str, Any]:
        self.failure = ActuatorFailure.draw(
            self.tape, FAILURE_STEP_RANGE, len(self.JOINTS), SEVERITY_RANGE
        )
        return self.failure.info("joint", self.JOINTS)

    def _transform_action(self, action: np.ndarray, t: int) -> np.ndarray:
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return self.failure.cap(action) if t >= self.failure.step else action

    def _terminated(self, obs: np.ndarray, terminated: bool, info: dict[str, Any]) -> bool:
        return terminated or self.payload_on_ground()

    def _outcome(self, obs: np.ndarray, terminated: bool, info: dict[str, Any]) -> str:
        return "payload_on_ground"  # the only termination: unhealthy termination is off


class HopperPayload(_PayloadMixin, HopperEnv):
    """Hopper-v5 carrying a payload of size 0.75, with a joint failure."""

    benchmark_id = "hopper"
    metadata = HopperEnv.metadata
    JOINTS = ("thigh", "leg", "foot")
    STOCK_XML = "hopper.xml"
    PAYLOAD_SIZE = 0.75


class WalkerPayload(_PayloadMixin, Walker2dEnv):
    """Walker2d-v5 carrying a payload of size 0.5, with a joint failure."""

    benchmark_id = "walker"
    metadata = Walker2dEnv.metadata
    JOINTS = ("thigh_right", "leg_right", "foot_right", "thigh_left", "leg_left", "foot_left")
    STOCK_XML = "walker2d_v5.xml"
    PAYLOAD_SIZE = 0.5
