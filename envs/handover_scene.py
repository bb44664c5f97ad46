"""The MuJoCo side of HandOver-v0: the model, named elements, per-episode placement, the
physics-rate inner loop and the wrist sensor pipeline.

Kept apart from the Gymnasium class so the env file reads as the documentation page and the
physics can be exercised (and benchmarked) without the Gym wrapper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from typing import NamedTuple

import mujoco
import mujoco.rollout
import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.scenario import Scenario
from handover_gym.envs.spaces import GRAVITY, ORIENTATIONS
from handover_gym.envs.wrench import (
    Payload,
    combine_bodies,
    einsum,
    inertial_matrix,
    motion_features,
)

FloatArray = NDArray[np.float64]

ARM_JOINTS: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 8))
#: Home pose (rad): pinch point at (0.52, 0, 1.25) m with the gripper pointing along +x and
#: closing along y; found by damped least squares from the Panda's "ready" pose.
HOME_Q: tuple[float, ...] = (0.0, -0.8324, 0.0, -2.8584, 0.0, 3.5968, 0.7854)
#: Gripper tendon set-points (m): open, and closed past contact (force limit sets the grip).
GRIPPER_OPEN = 0.0
GRIPPER_CLOSED = 0.05
#: Finger travel at which the pads touch the 50 mm wide object (m).
GRIPPER_CONTACT = 0.022
#: Travel of each partner finger at which its pad touches the 50 mm wide object (m): the pads'
#: inner faces start 50 mm from the hand's centre line (``envs/assets/handover.xml``).
PARTNER_PAD_CONTACT = 0.0245
#: World position of the partner's shoulder frame (the hand's servos are relative to it).
PARTNER_ORIGIN = np.array([1.35, 0.0, 1.25])
#: Obstacle geometry (half sizes, m), as in the XML.
BOTTLE_HALF = (0.04, 0.18)
BOX_HALF = (0.07, 0.07, 0.15)
TABLE_TOP = 0.75
#: Side positions of the obstacles when they are not in the path.
BOTTLE_ASIDE = (0.75, 0.42, TABLE_TOP + 0.18)
BOX_ASIDE = (0.75, -0.42, TABLE_TOP + 0.15)

#: Pair contact sensors, in the order of the rows of ``PeriodRecord.contacts``.
CONTACT_NAMES = (
    "object_table",
    "object_bottle",
    "object_box",
    "gripper_table",
    "gripper_bottle",
    "gripper_box",
    "object_floor",
    "object_palm",
    "gripper_partner",
)


def _per_step(limits: float | FloatArray, n: int) -> list[float]:
    """One force limit per physics step, as Python floats."""
    values = np.asarray(limits, dtype=np.float64)
    return (values if values.shape == (n,) else np.broadcast_to(values, (n,))).tolist()


def _columns(indices: FloatArray | int) -> slice | FloatArray | int:
    """A slice for consecutive actuator indices (cheaper to assign through), else as given."""
    idx = np.atleast_1d(np.asarray(indices))
    if idx.ndim == 1 and idx.size > 1 and bool(np.all(np.diff(idx) == 1)):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return indices


class _ControlColumns(NamedTuple):
    """Where each set-point goes in a row of ``MjData.ctrl``."""

    arm: slice | FloatArray | int
    gripper: slice | FloatArray | int
    hand: slice | FloatArray | int
    fingers: slice | FloatArray | int


def asset_path(name: str = "handover.xml") -> str:
    """Filesystem path of a bundled MJCF asset."""
    return str(resources.files("handover_gym.envs.assets").joinpath(name))


class PeriodRecord(NamedTuple):
    """What one control period's physics steps recorded (n samples)."""

    wrench_raw: FloatArray  # (n, 6) noisy, uncompensated sensor wrench (sensor frame)
    wrench: FloatArray  # (n, 6) compensated wrench
    held_load: FloatArray  # (n,) raw force along world up, N
    pads: FloatArray  # (n, 2) robot pad normal forces, N
    partner_pads: FloatArray  # (n, 2) partner pad squeeze (force along the closing axis), N
    contacts: FloatArray  # (len(CONTACT_NAMES), n) contact force magnitudes, N
    partner_lift: FloatArray  # (n,) upward force of the partner's pads and palm on the object
    pinch_pos: FloatArray  # (n, 3) pinch point, world, m
    partner_force: FloatArray  # (n, 3) net force of the partner's pads and palm, world, N


@dataclass(frozen=True)
class SceneOptions:
    """What HandOver-v1's world changes in the fixed MJCF (HandOver-v0: the defaults).

    Attributes
    ----------
    free_obstacles : bool
        The bottle and the box stand free (a free joint each) on fixed stands, so a hit tips
        or slides them instead of meeting a wall.
    bottle_mass, box_mass : float
        Their masses (kg), when free.
    obstacle_friction : float
        Sliding friction of the free obstacles (on their stands and on the object).
    hand_timeconst : float or None
        Contact time constant (s) of the partner's palm and finger pads: a human hand is
        compliant; None keeps the MJCF's stiff 4 ms pads.
    gripper_kp : float or None
        Stiffness of the gripper's finger servo (N/m on the tendon) and ``gripper_force``
        its force limit (N per pad), for a force-controlled gripper
        (:class:`~handover_gym.envs.gripper.GripperSpec`); None keeps the MJCF's (3000 N/m,
        35 N per pad).
    """

    free_obstacles: bool = False
    bottle_mass: float = 0.5
    box_mass: float = 0.2
    obstacle_friction: float = 0.4
    hand_timeconst: float | None = None
    gripper_kp: float | None = None
    gripper_force: float | None = None


#: Half height of the fixed stands free obstacles stand on (m): tall enough to reach any
#: height the object passes at from below the floor.
STAND_HALF = (0.08, 0.08, 0.7)


#: Exchange point: the handle's target is this far in front of where the partner's fingers
#: will close (m), in the partner's hand frame.
STANDOFF = 0.10
#: Clearance between the partner's palm and the object's end when the fingers close (m).
PALM_CLEARANCE = 0.025
#: Margin between the object's front and the partner's finger line (m).
FINGER_MARGIN = 0.012
#: The partner's fingers close at least this far beyond the handle (m).
MIN_GRASP_DEPTH = 0.06
#: How far the object's lowest point dips into the table in a table scenario (m).
TABLE_DIP = 0.04
#: Where the partner's hand waits, relative to its pre-grasp point (m, world).
HAND_REST_FROM_PREGRASP = (0.32, 0.0, -0.05)
#: Where the partner's hand is put before the geometry is measured (m, world).
HAND_PARKED = (1.2, 0.25, 0.95)
#: An obstacle stands this far along the path from the handle, plus this much per unit of
#: ``obstacle_fraction`` (m) ...
OBSTACLE_ALONG = (0.10, 0.12)
#: ... with its top this far above the object's lowest point (m).
OBSTACLE_OVERLAP = 0.05


def _free_obstacles(spec: mujoco.MjSpec, options: SceneOptions) -> None:
    """Give the bottle and the box a free joint, their masses and friction, and a fixed
    stand each (moved under the obstacle per episode)."""
    for name, mass in (("bottle", options.bottle_mass), ("box", options.box_mass)):
        body = spec.body(name)
        body.add_freejoint(name=name)
        geom = spec.geom(name)
        geom.mass = mass
        geom.friction = [options.obstacle_friction, 0.005, 0.0001]
        stand = spec.worldbody.add_body(name=f"{name}_stand", pos=[0.0, 0.0, -2.0])
        stand.add_geom(
            name=f"{name}_stand",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(STAND_HALF),
            rgba=[0.62, 0.45, 0.3, 1.0],
            friction=[options.obstacle_friction, 0.005, 0.0001],
            solref=[0.004, 1.0],
        )


class EpisodeGeometry(NamedTuple):
    """Where things are for one episode (world frame, m), measured after placement."""

    handle_from_pinch: FloatArray  # handle minus pinch point
    pinch_mat: FloatArray  # (3, 3) orientation of the pinch site
    grasp_offset: FloatArray  # partner hand origin minus handle at the grasp
    bump_offset: FloatArray  # partner hand origin minus handle for a bump
    pregrasp: FloatArray  # partner hand origin at the end of its reach
    hand_rest: FloatArray  # partner hand origin at rest


def _gripper_servo(spec: mujoco.MjSpec, options: SceneOptions) -> None:
    """A stiffer, stronger finger servo for a force-controlled gripper (the tendon carries
    both pads: twice the force per pad)."""
    act = spec.actuator("gripper")
    if options.gripper_kp is not None:
        act.gainprm[0] = options.gripper_kp
        act.biasprm[1] = -options.gripper_kp
    if options.gripper_force is not None:
        act.forcerange = [-2.0 * options.gripper_force, 2.0 * options.gripper_force]


def _element_id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    """The id of the named element of ``kind`` (an error naming it if the MJCF lacks it)."""
    i = int(mujoco.mj_name2id(model, kind, name))
    if i < 0:
        raise KeyError(f"the hand-over MJCF has no {kind.name} named {name!r}")
    return i


def _scene_spec(options: SceneOptions) -> mujoco.MjSpec:
    """The bundled MJCF with ``options``' changes, ready to compile."""
    spec = mujoco.MjSpec.from_file(asset_path())
    if options.free_obstacles:
        _free_obstacles(spec, options)
    if options.hand_timeconst is not None:
        for name in ("palm", "partner_pad_left", "partner_pad_right"):
            spec.geom(name).solref = [options.hand_timeconst, 1.0]
    _gripper_servo(spec, options)
    return spec


class HandOverScene:
    """Model, data and named elements of the hand-over scene.

    ``options`` changes the fixed MJCF for HandOver-v1 (free obstacles on stands, a compliant
    partner hand) before it is compiled; the defaults are HandOver-v0's scene.
    """

    def __init__(self, options: SceneOptions | None = None) -> None:
        self.options = options = options or SceneOptions()
        spec = _scene_spec(options)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._ring_props = self._object_variants(spec)
        self._find_joints_and_actuators()
        self._find_bodies_and_sites()
        self._find_sensors()
        self._period_columns()
        self._period_buffers()

    def _find_joints_and_actuators(self) -> None:
        """Addresses of the arm's, the gripper's, the partner's and the object's joints and
        actuators."""
        m = self.model

        def jid(name: str) -> int:
            return _element_id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        def aid(name: str) -> int:
            return _element_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

        self.arm_qadr = np.array([m.jnt_qposadr[jid(j)] for j in ARM_JOINTS])
        self.arm_dadr = np.array([m.jnt_dofadr[jid(j)] for j in ARM_JOINTS])
        self.arm_act = np.array([aid(j) for j in ARM_JOINTS])
        self.arm_range = m.jnt_range[[jid(j) for j in ARM_JOINTS]].copy()
        self.gripper_act = aid("gripper")
        self._gripper_forcerange = m.actuator_forcerange[self.gripper_act].copy()
        self.finger_qadr = np.array(
            [m.jnt_qposadr[jid("finger_left")], m.jnt_qposadr[jid("finger_right")]]
        )
        left, right = (int(i) for i in self.finger_qadr)
        self.finger_qadr_pair = (left, right)  # as ints, for scalar reads
        self.hand_qadr = np.array([m.jnt_qposadr[jid(f"hand_{a}")] for a in "xyz"])
        self.hand_act = np.array([aid(f"hand_{a}") for a in "xyz"])
        self.partner_finger_qadr = np.array(
            [m.jnt_qposadr[jid("partner_left")], m.jnt_qposadr[jid("partner_right")]]
        )
        self.partner_finger_act = np.array([aid("partner_left"), aid("partner_right")])
        self.object_qadr = int(m.jnt_qposadr[jid("bidule")])
        self.object_dadr = int(m.jnt_dofadr[jid("bidule")])
        self.obstacle_qadr: dict[str, int] = {}
        self.obstacle_dadr: dict[str, int] = {}
        if self.options.free_obstacles:
            for name in ("bottle", "box"):
                self.obstacle_qadr[name] = int(m.jnt_qposadr[jid(name)])
                self.obstacle_dadr[name] = int(m.jnt_dofadr[jid(name)])

    def _find_bodies_and_sites(self) -> None:
        """Ids of the bodies, geoms and sites the episode places, weighs or reads."""
        m = self.model

        def bid(name: str) -> int:
            return _element_id(m, mujoco.mjtObj.mjOBJ_BODY, name)

        def gid(name: str) -> int:
            return _element_id(m, mujoco.mjtObj.mjOBJ_GEOM, name)

        def site(name: str) -> int:
            return _element_id(m, mujoco.mjtObj.mjOBJ_SITE, name)

        self.object_body = bid("bidule")
        self.gripper_bodies = np.array([bid("gripper"), bid("finger_left"), bid("finger_right")])
        self.hand_body = bid("partner_hand")
        self.bottle_body = bid("bottle")
        self.box_body = bid("box")
        self.stand_body: dict[str, int] = {}
        if self.options.free_obstacles:
            for name in ("bottle", "box"):
                self.stand_body[name] = bid(f"{name}_stand")
        self.ring_geoms = (gid("ring1"), gid("ring2"))
        self.object_geoms = (gid("bidule_body"), gid("bidule_antenna"), *self.ring_geoms)
        self.ring_rgba = m.geom_rgba[list(self.ring_geoms)].copy()
        self.wrist_site = site("wrist_ft")
        self.pinch_site = site("pinch")
        self.handle_site = site("handle")
        self.robot_grasp_site = site("robot_grasp")
        self.palm_site = site("palm")

    def _find_sensors(self) -> None:
        """Where each sensor's values sit in a sensordata row (the wrist's, the pads', the
        contacts'), checked where the period's reads rely on adjacency."""
        m = self.model

        def sensor(name: str) -> slice:
            i = _element_id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            adr = int(m.sensor_adr[i])
            return slice(adr, adr + int(m.sensor_dim[i]))

        self.s_force = sensor("wrist_force")
        self.s_torque = sensor("wrist_torque")
        if self.s_force.stop != self.s_torque.start:
            raise RuntimeError("wrist force and torque sensors must be adjacent in the MJCF")
        self.s_wrench = slice(self.s_force.start, self.s_torque.stop)
        self.s_acc = sensor("wrist_acc")
        self.s_gyro = sensor("wrist_gyro")
        self.s_angacc = sensor("wrist_angacc")
        # x, y, z axes adjacent in sensordata: 9 values = R's columns
        self.s_axes = slice(sensor("wrist_xaxis").start, sensor("wrist_zaxis").stop)
        if self.s_axes.stop - self.s_axes.start != 9:
            raise RuntimeError("wrist axis sensors must be adjacent in the MJCF")
        self.s_pads = [sensor("pad_left").start, sensor("pad_right").start]
        # y component of the force of each partner pad on the object (after the "found" slot)
        self.s_partner_pads = [
            sensor("partner_pad_left").start + 2,
            sensor("partner_pad_right").start + 2,
        ]
        # contact sensors: "found" then the 3-D force; gathered in one fancy index per period
        self._contact_cols = np.array(
            [[sensor(name).start + 1 + k for k in range(3)] for name in CONTACT_NAMES]
        )
        # z components of the partner's pad and palm forces on the object (world frame)
        self._lift_cols = np.array(
            [sensor(n).start + 3 for n in ("partner_pad_left", "partner_pad_right", "object_palm")]
        )
        # the partner's pad and palm forces on the object (world frame), (3 sensors, 3 axes)
        self._partner_force_cols = np.array(
            [
                [sensor(n).start + 1 + k for k in range(3)]
                for n in ("partner_pad_left", "partner_pad_right", "object_palm")
            ]
        )
        self.s_wrist_pos = sensor("wrist_pos")
        self.s_pinch_pos = sensor("pinch_pos")
        self.nsensordata = int(m.nsensordata)

    def _period_columns(self) -> None:
        """The period's reads and writes as slices and strided views where the columns are
        consecutive (cheaper than fancy indices)."""
        self._partner_sign = np.array([-1.0, 1.0])  # left pad pushes -y, right pad +y
        left, right = self.s_partner_pads
        # the two columns as a strided slice (a view instead of a gather)
        self._partner_cols: slice | list[int] = (
            slice(left, right + 1, right - left) if right > left else self.s_partner_pads
        )
        self._ctrl_cols = _ControlColumns(
            _columns(self.arm_act),
            self.gripper_act,
            _columns(self.hand_act),
            _columns(self.partner_finger_act),
        )
        # contact sensors adjacent in CONTACT_NAMES order ("found" + 3-D force each): one
        # strided view instead of a fancy index per period
        cols = self._contact_cols
        base = int(cols[0, 0]) - 1
        expected = base + 4 * np.arange(len(CONTACT_NAMES))[:, None] + np.arange(1, 4)[None, :]
        self._contact_block = base if np.array_equal(cols, expected) else None
        self._pad_cols = _columns(np.array(self.s_pads))
        self._arm_dofs = _columns(self.arm_dadr)

    def _period_buffers(self) -> None:
        """Views of the data's buffers, the payload's state and the rollout's buffers, made
        once for the scene's life."""
        m, d = self.model, self.data
        # views of the data's buffers (valid for the data's life): the wrist site's
        # orientation (3, 3) and position, and the applied joint forces
        self._wrist_views = (
            d.site_xmat[self.wrist_site].reshape(3, 3),
            d.site_xpos[self.wrist_site],
            d.qfrc_applied,
        )
        self._gripper_body = int(self.gripper_bodies[0])
        self._limit_rows = (
            int(self.partner_finger_act[0]),
            int(self.partner_finger_act[1]),
            int(self.gripper_act),
        )
        self.payload = Payload(0.0, np.zeros(3), np.zeros((3, 3)))
        self._inertial_matrix = np.zeros((15, 6))
        self._jacp = np.zeros((3, m.nv))
        self.object_held = True
        # ``run`` steps through MuJoCo's rollout (the same mj_step calls, without a Python
        # loop): from the data's own state and warm start, with the controls and the applied
        # joint forces of every step given; the data ends as the loop would leave it.
        self._rollout = mujoco.rollout.Rollout(nthread=0)
        self._models, self._datas = [m], [d]
        self._control_spec = int(
            mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED
        )
        self._state_spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._state0 = np.empty((1, mujoco.mj_stateSize(m, self._state_spec)))
        self._warmstart0 = np.empty((1, m.nv))
        self._warnings = d.warning.number  # a view of the data's warning counts

    @property
    def warning_counts(self) -> NDArray[np.int32]:
        """MuJoCo's warning counts by ``mjtWarning`` (a view: it follows the data)."""
        return self._warnings

    # ------------------------------------------------------------------ object variants
    @staticmethod
    def _object_variants(
        spec: mujoco.MjSpec,
    ) -> dict[int, tuple[float, FloatArray, FloatArray, FloatArray]]:
        """Mass, CoM, inertia frame and principal inertia of the object with 0, 1, 2 rings.

        Compiled once from the MJCF with the absent rings massless, so MuJoCo's own inertia
        computation is the single source of the object's mass properties.
        """
        variants = {}
        ring1, ring2 = spec.geom("ring1"), spec.geom("ring2")
        masses = (ring1.mass, ring2.mass)
        for rings in (0, 1, 2):
            ring1.mass = masses[0] if rings >= 1 else 0.0
            ring2.mass = masses[1] if rings >= 2 else 0.0
            model = spec.compile()
            body = model.body("bidule")
            variants[rings] = (
                float(body.mass[0]),
                body.ipos.copy(),
                body.iquat.copy(),
                body.inertia.copy(),
            )
        ring1.mass, ring2.mass = masses
        return variants

    def set_object(self, rings: int) -> None:
        """Give the object ``rings`` rings: mass properties and ring geoms on or off."""
        m = self.model
        mass, ipos, iquat, inertia = self._ring_props[rings]
        b = self.object_body
        m.body_mass[b] = mass
        m.body_ipos[b] = ipos
        m.body_iquat[b] = iquat
        m.body_inertia[b] = inertia
        for k, g in enumerate(self.ring_geoms):
            on = k < rings
            m.geom_contype[g] = 1 if on else 0
            m.geom_conaffinity[g] = 1 if on else 0
            m.geom_rgba[g] = self.ring_rgba[k] if on else (0, 0, 0, 0)

    # ------------------------------------------------------------------ kinematics helpers
    def site_pos(self, site: int) -> FloatArray:
        return self.data.site_xpos[site].copy()

    def site_mat(self, site: int) -> FloatArray:
        return self.data.site_xmat[site].reshape(3, 3).copy()

    def _object_bounds(self) -> tuple[FloatArray, FloatArray]:
        """World axis-aligned bounds (low, high) of the object's visible geoms, current pose."""
        m, d = self.model, self.data
        low, high = np.full(3, math.inf), np.full(3, -math.inf)
        for g in self.object_geoms:
            if m.geom_rgba[g][3] == 0:  # an absent ring
                continue
            half = m.geom_size[g].copy()
            if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER:
                half = np.array([half[0], half[0], half[1]])
            extent = np.abs(d.geom_xmat[g].reshape(3, 3)) @ half
            low = np.minimum(low, d.geom_xpos[g] - extent)
            high = np.maximum(high, d.geom_xpos[g] + extent)
        return low, high

    def object_lowest_offset(self) -> float:
        """Height of the object's lowest point below the pinch point (m), current pose."""
        return float(self.site_pos(self.pinch_site)[2] - self._object_bounds()[0][2])

    def object_front_offset(self) -> float:
        """How far the object reaches beyond its handle towards the partner (+x), m."""
        return float(self._object_bounds()[1][0] - self.site_pos(self.handle_site)[0])

    # ------------------------------------------------------------------ episode placement
    def place(self, scenario: Scenario, hand_rest: FloatArray) -> None:
        """Reset the state for ``scenario``: arm at home holding the object, partner at rest."""
        m, d = self.model, self.data
        self.set_object(scenario.rings)
        mujoco.mj_setConst(m, d)  # derived constants of the new mass; resets qpos to qpos0
        mujoco.mj_resetData(m, d)
        d.qpos[self.arm_qadr] = HOME_Q
        d.ctrl[self.arm_act] = HOME_Q
        d.qpos[self.finger_qadr] = GRIPPER_CONTACT - 0.0005
        d.ctrl[self.gripper_act] = GRIPPER_CLOSED
        d.qpos[self.hand_qadr] = hand_rest - PARTNER_ORIGIN
        d.ctrl[self.hand_act] = hand_rest - PARTNER_ORIGIN
        d.ctrl[self.partner_finger_act] = 0.0
        m.actuator_forcerange[self.gripper_act] = self._gripper_forcerange  # a release lowers it
        m.actuator_forcerange[self.hand_act] = (-scenario.pull_force, scenario.pull_force)
        m.actuator_forcerange[self.partner_finger_act] = (
            -scenario.grasp_force,
            scenario.grasp_force,
        )
        self.set_obstacle("bottle", BOTTLE_ASIDE)
        self.set_obstacle("box", BOX_ASIDE)
        mujoco.mj_kinematics(m, d)
        # Object: robot grasp site at the pinch point, long axis rotated about the closing axis.
        angle = ORIENTATIONS[scenario.orientation]
        quat = np.array([math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0])
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        grasp_local = m.site_pos[self.robot_grasp_site]
        pinch = d.site_xpos[self.pinch_site]
        d.qpos[self.object_qadr : self.object_qadr + 3] = pinch - rot.reshape(3, 3) @ grasp_local
        d.qpos[self.object_qadr + 3 : self.object_qadr + 7] = quat
        mujoco.mj_forward(m, d)
        self.object_held = True

    def prepare_episode(self, s: Scenario) -> EpisodeGeometry:
        """Place everything for ``s`` and measure the exchange geometry the partner plans with.

        The arm is at home holding the object, the partner's hand at rest in front of the
        exchange point, the obstacle (if any) in the object's way.
        """
        self.place(s, hand_rest=np.array(HAND_PARKED))
        pinch0 = self.site_pos(self.pinch_site)
        handle0 = self.site_pos(self.handle_site)
        handle_from_pinch = handle0 - pinch0
        front = self.object_front_offset()
        grasp_x = max(MIN_GRASP_DEPTH, front + FINGER_MARGIN + PALM_CLEARANCE)
        grasp_offset = np.array([grasp_x, 0.0, 0.0])
        bump_offset = np.array([front + FINGER_MARGIN - s.bump_depth, 0.0, 0.0])
        lowest = self.object_lowest_offset()
        meeting = handle0 + np.asarray(s.meeting_offset)
        if s.obstacle == "table":
            # Exchange point low enough that the object's lowest point dips into the table.
            meeting[2] = TABLE_TOP - TABLE_DIP + lowest + handle_from_pinch[2]
        pregrasp = meeting + grasp_offset + np.array([STANDOFF, 0.0, 0.0])
        hand_rest = pregrasp + np.array(HAND_REST_FROM_PREGRASP)
        self.move_hand(hand_rest)
        if s.obstacle in ("bottle", "box"):
            self.place_obstacle(s, pinch0[2] - lowest, handle0, meeting)
        return EpisodeGeometry(
            handle_from_pinch=handle_from_pinch,
            pinch_mat=self.site_mat(self.pinch_site),
            grasp_offset=grasp_offset,
            bump_offset=bump_offset,
            pregrasp=pregrasp,
            hand_rest=hand_rest,
        )

    def place_obstacle(
        self, s: Scenario, low_point: float, handle0: FloatArray, meeting: FloatArray
    ) -> None:
        """Put the scenario's obstacle in the object's way, its top above the object's
        lowest point ``low_point`` (m), ``obstacle_fraction`` of the way to the exchange
        point."""
        direction = meeting - handle0
        direction[2] = 0.0
        direction /= max(float(np.linalg.norm(direction)), 1e-9)
        along = OBSTACLE_ALONG[0] + OBSTACLE_ALONG[1] * s.obstacle_fraction
        if s.obstacle == "bottle":
            radius, half_h = BOTTLE_HALF
            centre = handle0 + direction * (along + radius)
            centre[2] = low_point + OBSTACLE_OVERLAP - half_h
            self.set_obstacle("bottle", centre, stand=True)
        else:
            half = BOX_HALF
            centre = handle0 + direction * (along + half[0])
            centre[2] = low_point + OBSTACLE_OVERLAP - half[2]
            self.set_obstacle("box", centre, stand=True)
        mujoco.mj_forward(self.model, self.data)

    def set_obstacle(self, name: str, centre: object, stand: bool = False) -> None:
        """Put obstacle ``name`` (``"bottle"`` or ``"box"``) with its centre at ``centre``.

        A fixed obstacle (HandOver-v0) is moved as a body; a free one is placed upright at
        rest through its free joint, standing on its stand (moved under it when ``stand``,
        else parked below the floor) or on the table.
        """
        centre = np.asarray(centre, dtype=float)
        if not self.options.free_obstacles:
            body = self.bottle_body if name == "bottle" else self.box_body
            self.model.body_pos[body] = centre
            return
        half_h = BOTTLE_HALF[1] if name == "bottle" else BOX_HALF[2]
        adr = self.obstacle_qadr[name]
        self.data.qpos[adr : adr + 3] = centre
        self.data.qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)
        dof = self.obstacle_dadr[name]
        self.data.qvel[dof : dof + 6] = 0.0
        top = centre[2] - half_h  # the stand's top is the obstacle's bottom
        below = np.array([centre[0], centre[1], -2.0 * STAND_HALF[2]])
        where = np.array([centre[0], centre[1], top - STAND_HALF[2]]) if stand else below
        self.model.body_pos[self.stand_body[name]] = where

    def partner_squeeze(self) -> FloatArray:
        """Current squeeze of the partner's two pads on the object (N, along the closing axis)."""
        return np.asarray(self.data.sensordata[self._partner_cols] * self._partner_sign)

    def place_in_partner_hand(
        self, hand: FloatArray, grasp_offset: FloatArray, finger_set: float, grip: float
    ) -> None:
        """Receive-v0: the object between the partner's pads, the robot's gripper open.

        The partner's hand origin at ``hand`` (world, m) at rest, the object moved (its
        orientation kept) so its handle is ``grasp_offset`` in front of the hand, the
        partner's pads just touching it with their servo at ``finger_set`` (m) and force
        limit ``grip`` (N per pad), the robot's fingers fully open; the robot's payload is its
        gripper alone.
        """
        m, d = self.model, self.data
        self.move_hand(hand)
        adr = self.object_qadr
        d.qpos[adr : adr + 3] += hand - np.asarray(grasp_offset) - self.site_pos(self.handle_site)
        d.qvel[self.object_dadr : self.object_dadr + 6] = 0.0
        d.qpos[self.partner_finger_qadr] = PARTNER_PAD_CONTACT
        d.ctrl[self.partner_finger_act] = finger_set
        m.actuator_forcerange[self.partner_finger_act] = (-grip, grip)
        d.qpos[self.finger_qadr] = GRIPPER_OPEN
        d.ctrl[self.gripper_act] = GRIPPER_OPEN
        self.object_held = False
        mujoco.mj_forward(m, d)

    def move_hand(self, hand: FloatArray) -> None:
        """Put the partner's hand origin at ``hand`` (world, m), at rest."""
        self.data.qpos[self.hand_qadr] = hand - PARTNER_ORIGIN
        self.data.ctrl[self.hand_act] = hand - PARTNER_ORIGIN
        mujoco.mj_forward(self.model, self.data)

    def settle(self, seconds: float) -> None:
        """Step the physics with the current controls (grip settles before the episode)."""
        for _ in range(round(seconds / self.model.opt.timestep)):
            mujoco.mj_step(self.model, self.data)

    def update_payload(self) -> None:
        """Refresh the payload the robot believes its wrist sensor carries.

        Gripper bodies, plus the object while the robot holds it; from the model's own mass
        properties (the robot knows its gripper and the object it was given).
        """
        d, m = self.data, self.model
        bodies = list(self.gripper_bodies)
        if self.object_held:
            bodies.append(self.object_body)
        self.payload = combine_bodies(
            m.body_mass[bodies],
            d.xipos[bodies],
            d.ximat[bodies].reshape(-1, 3, 3),
            m.body_inertia[bodies],
            d.site_xpos[self.wrist_site],
            d.site_xmat[self.wrist_site].reshape(3, 3),
        )
        self._inertial_matrix = inertial_matrix(self.payload)

    def compensate_payload_gravity(self) -> None:
        """Feed forward the payload's weight to the arm joints (``qfrc_applied``).

        The arm links carry MuJoCo gravity compensation; the payload (gripper and held object)
        must not (the wrist sensor has to feel its weight), so like a real arm controller with
        a configured load we add ``J_com^T m g`` for the payload at its centre of mass. Without
        it the position servos sag by a few mrad under the load. Called at the control rate.
        """
        m, d = self.model, self.data
        rot, origin, applied = self._wrist_views
        com = origin + rot @ self.payload.com
        mujoco.mj_jac(m, d, self._jacp, None, com, self._gripper_body)
        lift = self.payload.mass * GRAVITY
        dofs = self._arm_dofs
        applied[dofs] = self._jacp[2, dofs] * lift

    # ------------------------------------------------------------------ inner loop
    def run(
        self,
        arm: FloatArray,
        gripper: float | FloatArray,
        hand: FloatArray,
        fingers: FloatArray,
        finger_limits: FloatArray | None = None,
        gripper_limits: FloatArray | None = None,
        gripper_open_force: float | None = None,
    ) -> FloatArray:
        """Step the physics once per row of set-points; return the sensordata rows (n, ns).

        ``arm`` (n, 7) joint set-points (rad), ``gripper`` the gripper tendon set-point (m; one
        value or one per row), ``hand`` (n, 3) partner hand origin (world, m), ``fingers``
        (n,) partner finger set-points (m), ``finger_limits`` (n,) force limit of each
        partner pad (N; None keeps the scenario's constant limit), ``gripper_limits`` (n,)
        force limit of the gripper's tendon actuator (N; None keeps the MJCF's), squeezing
        and opening alike unless ``gripper_open_force`` (N) sets the opening side: a gripper
        that lets go still drives its fingers open at its speed.
        """
        m, d = self.model, self.data
        n = arm.shape[0]
        nu = m.nu
        control = np.empty((1, n, nu + m.nv))  # per step: ctrl, then qfrc_applied
        rows = control[0, :, :nu]
        cols = self._ctrl_cols
        rows[:, cols.arm] = arm
        rows[:, cols.gripper] = gripper
        rows[:, cols.hand] = hand - PARTNER_ORIGIN
        rows[:, cols.fingers] = fingers[:, None]
        control[0, :, nu:] = d.qfrc_applied
        out = np.empty((1, n, self.nsensordata))
        if finger_limits is None and gripper_limits is None:
            self._stretch(control, out, 0, n)
            return out[0]
        # Force limits per physics step: the steps run in stretches of constant limits,
        # written into the model's array before each stretch. A limit not given stays what
        # the model has (the MJCF's ranges and the scenario's are symmetric).
        fr = m.actuator_forcerange
        a_left, a_right, a_grip = self._limit_rows
        pads = None if finger_limits is None else _per_step(finger_limits, n)
        grip = None if gripper_limits is None else _per_step(gripper_limits, n)
        constant = (
            n > 0
            and (pads is None or pads.count(pads[0]) == n)
            and (grip is None or grip.count(grip[0]) == n)
        )  # the common period: one stretch (list.count compares as == does)
        start = 0
        for i in range(n if constant else 1, n + 1):
            if (
                i < n
                and (pads is None or pads[i] == pads[start])
                and (grip is None or grip[i] == grip[start])
            ):
                continue
            if pads is not None:
                p = pads[start]
                fr[a_left, 0] = fr[a_right, 0] = -p
                fr[a_left, 1] = fr[a_right, 1] = p
            if grip is not None:
                g = grip[start]
                opening = g if gripper_open_force is None else max(g, gripper_open_force)
                fr[a_grip, 0], fr[a_grip, 1] = -opening, g
            self._stretch(control, out, start, i)
            start = i
        return out[0]

    def _stretch(self, control: FloatArray, out: FloatArray, start: int, stop: int) -> None:
        """Physics steps ``start`` to ``stop`` of ``control`` (1, n, nu + nv), their
        sensordata into ``out`` (1, n, nsensordata)."""
        m, d = self.model, self.data
        if stop - start == 1:  # one step: cheaper than the rollout's setup
            self._step_loop(control, out, start, stop)
            return
        mujoco.mj_getState(m, d, self._state0[0], self._state_spec)
        self._warmstart0[0] = d.qacc_warmstart
        warnings = self._warnings
        counted = warnings.copy()  # the rollout starts its own count from zero
        self._rollout.rollout_.rollout(
            self._models,
            self._datas,
            stop - start,
            self._control_spec,
            self._state0,
            self._warmstart0,
            control[:, start:stop],
            None,
            out[:, start:stop],
            None,
        )
        if warnings.any():
            # A warning (a diverging step that reset the data, a full contact buffer, ...)
            # stops the rollout there; the loop steps on: the stretch again, as the loop.
            mujoco.mj_setState(m, d, self._state0[0], self._state_spec)
            d.qacc_warmstart[:] = self._warmstart0[0]
            d.qfrc_applied[:] = control[0, start, m.nu :]
            warnings[:] = counted
            self._step_loop(control, out, start, stop)
        else:
            warnings[:] = counted

    def _step_loop(self, control: FloatArray, out: FloatArray, start: int, stop: int) -> None:
        """The plain loop: ``mj_step`` per row with its controls (the applied forces as the
        data holds them), the warnings counted on."""
        m, d = self.model, self.data
        ctrl, sensordata, nu = d.ctrl, d.sensordata, m.nu
        for i in range(start, stop):
            ctrl[:] = control[0, i, :nu]
            mujoco.mj_step(m, d)
            out[0, i] = sensordata

    def wrist_stream(self, sensordata: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The exact sensor wrench (n, 6), the sensor origin (n, 3, world, m) and the sensor
        frame's axes (n, 3, 3; ``axes[i, k]`` = column k of R) of sensordata rows: what a
        wrist model measures (views)."""
        axes = sensordata[:, self.s_axes].reshape(-1, 3, 3)
        return sensordata[:, self.s_wrench], sensordata[:, self.s_wrist_pos], axes

    def process(
        self,
        sensordata: FloatArray,
        noise: FloatArray,
        measured: tuple[FloatArray, FloatArray] | None = None,
    ) -> PeriodRecord:
        """Turn raw sensordata rows into the period's record (vectorised over samples).

        ``noise`` (n, 6) is added to the raw wrench before compensation, as on a real sensor.
        ``measured``: the raw (n, 6) and compensated (n, 6) wrench of a wrist model
        (HandOver-v1) used instead of the exact compensation.
        """
        axes = sensordata[:, self.s_axes].reshape(-1, 3, 3)  # axes[n, i] = column i of R
        if measured is None:
            raw = sensordata[:, self.s_wrench] + noise
            angacc = einsum("nij,nj->ni", axes, sensordata[:, self.s_angacc])  # R^T alpha
            motion = motion_features(sensordata[:, self.s_acc], sensordata[:, self.s_gyro], angacc)
            inertia = motion @ self._inertial_matrix
            wrench = raw - inertia
        else:
            raw, wrench = measured
        held = einsum("ni,ni->n", axes[:, :, 2], raw[:, :3])  # (R f)_z = sum_i R[2, i] f_i
        block = self._contact_block
        if block is None:
            forces = sensordata[:, self._contact_cols]  # (n, k, 3)
        else:  # the same (n, k, 3) values and layout, copied from a strided view
            k = len(CONTACT_NAMES)
            view = sensordata[:, block : block + 4 * k].reshape(-1, k, 4)[:, :, 1:]
            forces = np.ascontiguousarray(view)
        contacts = np.sqrt(einsum("nkj,nkj->kn", forces, forces))
        return PeriodRecord(
            wrench_raw=raw,
            wrench=wrench,
            held_load=held,
            pads=sensordata[:, self._pad_cols],
            partner_pads=sensordata[:, self._partner_cols] * self._partner_sign,
            contacts=contacts,
            partner_lift=np.add.reduce(sensordata[:, self._lift_cols], axis=1),  # .sum(axis=1)
            pinch_pos=sensordata[:, self.s_pinch_pos],
            partner_force=np.add.reduce(sensordata[:, self._partner_force_cols], axis=1),
        )
