"""The detector on the one real hand-over we have: the KTH recording replayed as a robot wrist.

The bundled KTH-RPL human-to-human hand-over (Khanna et al. 2023; one baton hand-over at
120 Hz, :func:`~handover_gym.envs.calibration.load_kth`) is fed to a streaming detector and the
detector-trigger policy as if the robot were the giver, holding the baton with HandOver-v1's
wrist. The mapping (also in ``docs/calibration.md``, "The KTH hand-over as a robot wrist sees
it"):

1. **The wrench**: the interaction sensor's six channels (it sits between the giver's and the
   taker's handles), their pre-contact mean removed (the mean over
   :data:`~handover_gym.envs.calibration.SHARE_BEFORE_WINDOW_S` of the taker's grip onset, the
   level :func:`~handover_gym.envs.calibration.load_share_from_interaction` calls 0).
2. **The rotation**: the smallest rotation that turns the recording's transfer direction (the
   force's change from that level to its level once the taker carries the baton) onto
   :data:`WRIST_TRANSFER_AXIS`, the sensor-frame direction along which the simulated wrist's
   compensated force changes while the partner takes the load. HandOver's wrist frame
   (``wrist_ft`` in ``envs/assets/handover.xml``) has world up along its +x axis at the
   exchange pose, and a firm grasp's load change reads along -x (the sensor reads the
   partner's lift as a force of the opposite sign: ``tests/evaluation/test_kth_replay.py``
   reads both off the scene and an episode). Forces and torques turn with the same rotation.
3. **The scale**: the whole wrench times the baton's weight over the recorded swing
   (7.85 N / 6.32 N): the interaction sensor carries neither its own mass nor the handles'
   mounts, a wrist carries the whole object; so the wrist's vertical load falls by
   ``weight x share`` with the recording's own load share.
4. **The lever**: the force taken at the pinch point, :data:`PINCH_OFFSET_M` from the sensor
   along its z axis (the scene's ``pinch`` site), adds its moment to the torque (a wrist sees the
   partner's pull through the gripper's length; in simulated firm grasps the torque change is
   the pinch-to-palm lever times the force change).
5. **The timing**: the whole recording (6.675 s: the giver lets the baton rest from about
   0.7 s, picks it up at about 1.9 s and lifts it 0.3 m to the meeting point), resampled from
   120 Hz to 1 kHz (polyphase, 25/3, :func:`scipy.signal.resample_poly`), on the recording's
   clock: the stream's time is the recording's. Starting the stream later (``start_s``: zero
   wrench, then the recording faded in) is an option for measuring what the start changes.
6. **The sensor**: the episode-level white noise of HandOver-v1 (a
   :class:`~handover_gym.envs.scenario.SensorNoise`, by default its class defaults, 0.1 N and
   5 mN·m, the middle of the ranges v1 draws; seeded) added to the raw wrench (the contact
   wrench plus the payload's weight along world up) before HandOver-v1's sensor model
   (:data:`~handover_gym.envs.handover_v1.V1_SENSOR`: 150 Hz anti-aliasing, 1/4 N
   quantisation), then the payload's weight (gripper + baton) compensated exactly; the arm is
   still, so no inertial residue is added.
7. **The observation** is built as HandOverEnv builds it (the period's last and mean
   compensated wrench, the force and torque peaks, the held load along world up, the payload
   the robot believes it carries, the time, the detector's latest probabilities; saturated and
   cast to float32), one 20 ms period at a time, after the detector has been fed the period's
   samples (``HandOverEnv.step``'s order). The policy's own ``predict`` decides; nothing of it is
   re-implemented here.

:func:`replay_kth` returns a :class:`KthReplay`: the detector's probabilities over time, the
load share, every non-continue action and when, and the KTH instants the check uses
(:func:`check_replay`).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import resample_poly

from handover_gym.envs.calibration import (
    KTH_BATON_MASS_KG,
    KTH_RATE_HZ,
    SHARE_BEFORE_WINDOW_S,
    KthRecording,
    load_kth,
    load_share_from_interaction,
    measure_kth,
    window_mean,
)
from handover_gym.envs.handover import own_detector
from handover_gym.envs.handover_v1 import V1_SENSOR
from handover_gym.envs.scenario import SensorNoise
from handover_gym.envs.sensor import ForceTorqueSensor
from handover_gym.envs.spaces import (
    GRAVITY,
    GRIPPER_MASS,
    OBS,
    OBS_SIZE,
    PHASES,
    Action,
    saturation_bounds,
)
from handover_gym.policies.scripted import DetectorTriggerPolicy, partner_share

FloatArray = NDArray[np.float64]

__all__ = [
    "FADE_S",
    "PINCH_OFFSET_M",
    "RELEASE_LATE_S",
    "WRIST_RATE_HZ",
    "WRIST_TRANSFER_AXIS",
    "KthReplay",
    "KthWrist",
    "check_replay",
    "kth_wrist",
    "main",
    "replay_kth",
    "transfer_rotation",
]

#: Sensor-frame direction of the compensated force's change while the partner takes the load
#: on HandOver's wrist (``wrist_ft``: world up is its +x axis at the exchange pose).
WRIST_TRANSFER_AXIS = (-1.0, 0.0, 0.0)
#: The ``pinch`` site in the ``wrist_ft`` frame (m): where the gripper holds the object.
PINCH_OFFSET_M = (0.0, 0.0, 0.21)
#: The wrist's sample rate (Hz) and the env's control period (samples).
WRIST_RATE_HZ = 1000.0
PERIOD_SAMPLES = 20
#: Fade-in of the recording when it starts later than its first sample (s).
FADE_S = 0.2
#: The release must come at most this long after the KTH giver let go (s; issue's check).
RELEASE_LATE_S = 0.3


def transfer_rotation(direction: ArrayLike, target: ArrayLike) -> FloatArray:
    """The smallest rotation (3, 3) turning unit ``direction`` onto unit ``target``.

    >>> r = transfer_rotation([0.0, 1.0, 0.0], WRIST_TRANSFER_AXIS)
    >>> np.round(r @ [0.0, 1.0, 0.0], 12).tolist()
    [-1.0, 0.0, 0.0]
    """
    a = np.asarray(direction, dtype=np.float64)
    b = np.asarray(target, dtype=np.float64)
    if a.shape != (3,) or b.shape != (3,) or not (np.all(np.isfinite(a)) and np.isfinite(b).all()):
        raise ValueError("direction and target must be finite 3-vectors")
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 or nb == 0:
        raise ValueError("direction and target must be non-zero")
    a, b = a / na, b / nb
    v, c = np.cross(a, b), float(a @ b)
    if c < -1.0 + 1e-12:  # opposite: half a turn about any axis normal to a
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _turn(axis: Sequence[float], degrees: float) -> FloatArray:
    """The rotation (3, 3) by ``degrees`` about unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    a = math.radians(degrees)
    return np.eye(3) + math.sin(a) * kx + (1.0 - math.cos(a)) * kx @ kx


@dataclass(frozen=True)
class KthWrist:
    """The KTH recording as HandOver-v1's wrist reads it (module docstring), at 1 kHz.

    Attributes: ``t`` (n,) s; ``contact`` (n, 6) the true contact wrench; ``raw`` (n, 6) the
    sensor's reading (payload included); ``wrench`` (n, 6) compensated; ``held_load`` (n,) raw
    force along world up, N; ``share`` (n,) the recording's load share; ``payload_weight`` N;
    ``rotation`` (3, 3); ``scale``; ``start_s``.
    """

    t: FloatArray
    contact: FloatArray
    raw: FloatArray
    wrench: FloatArray
    held_load: FloatArray
    share: FloatArray
    payload_weight: float
    rotation: FloatArray
    scale: float
    start_s: float


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


def _positive(name: str, value: Any) -> float:
    out = _number(name, value)
    if out <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return out


def _resample(x: FloatArray) -> FloatArray:
    """120 Hz -> 1 kHz along axis 0 (polyphase, 25/3, the ends extended as lines)."""
    up, down = int(WRIST_RATE_HZ / 40.0), int(KTH_RATE_HZ / 40.0)
    return np.asarray(resample_poly(x, up, down, axis=0, padtype="line"))


def kth_wrist(
    rec: KthRecording | None = None,
    noise: SensorNoise | None = None,
    seed: int = 0,
    *,
    lever_m: Sequence[float] = PINCH_OFFSET_M,
    scale: float | None = None,
    start_s: float = 0.0,
    twist_deg: float = 0.0,
) -> KthWrist:
    """The KTH hand-over mapped onto HandOver-v1's wrist (steps 1-6 of the module docstring).

    ``noise`` is the episode's sensor noise (white std, bias and drift per channel; default
    :class:`~handover_gym.envs.scenario.SensorNoise`'s defaults with ``seed`` as its seed).
    The other arguments vary the mapping, to measure what it depends on: ``lever_m`` the
    force's point of application in the sensor frame (m; zeros: the interaction torque alone),
    ``scale`` the wrench's factor (None: the weight over the recorded swing), ``start_s`` when
    the recording starts, faded in over :data:`FADE_S` (0: the whole recording), ``twist_deg``
    a further turn about :data:`WRIST_TRANSFER_AXIS` (the smallest rotation leaves that turn
    free; 0 by default).
    """
    rec = load_kth() if rec is None else rec
    noise = SensorNoise(seed=seed) if noise is None else noise
    if not isinstance(noise, SensorNoise):
        raise ValueError(f"noise must be a SensorNoise or None, got {type(noise).__name__}")
    m = measure_kth(rec)
    onset = m.taker_onset_s
    pre = window_mean(rec.t, rec.interaction, onset + SHARE_BEFORE_WINDOW_S[0],
                      onset + SHARE_BEFORE_WINDOW_S[1])  # fmt: skip
    share, swing = load_share_from_interaction(rec.t, rec.interaction[:, :3], onset)
    f_after = window_mean(rec.t, rec.interaction[:, :3], onset + 0.6, onset + 1.0)
    change: FloatArray = np.asarray(f_after, dtype=np.float64) - np.asarray(pre[:3])
    turn: FloatArray = _turn(WRIST_TRANSFER_AXIS, _number("twist_deg", twist_deg))
    rotation: FloatArray = turn @ transfer_rotation(change, WRIST_TRANSFER_AXIS)
    weight = KTH_BATON_MASS_KG * GRAVITY
    scale = weight / swing if scale is None else _positive("scale", scale)
    lever = np.asarray(lever_m, dtype=np.float64)
    if lever.shape != (3,) or not np.isfinite(lever).all():
        raise ValueError(f"lever_m must be a finite 3-vector (m), got {lever_m!r}")
    centred = rec.interaction - pre
    force = scale * centred[:, :3] @ rotation.T
    torque = scale * centred[:, 3:] @ rotation.T + np.cross(lever, force)
    start = _number("start_s", start_s)
    contact = _resample(np.hstack([force, torque]))
    n = contact.shape[0]
    t = np.arange(n) / WRIST_RATE_HZ
    if start > 0:
        contact *= np.clip((t - start) / FADE_S, 0.0, 1.0)[:, None]
    payload = (GRIPPER_MASS + KTH_BATON_MASS_KG) * GRAVITY
    load = np.zeros(6)
    load[:3] = -payload * np.asarray(WRIST_TRANSFER_AXIS)  # the weight along world up
    rng = np.random.default_rng(noise.seed)
    std = np.array([noise.force_std] * 3 + [noise.torque_std] * 3)
    white = rng.standard_normal((n, 6)) * std + np.asarray(noise.bias)
    white += np.outer(t, np.asarray(noise.drift))
    raw = ForceTorqueSensor(V1_SENSOR, rng).measure(contact + load + white)[0]
    share_1k = np.interp(t, rec.t, share)
    return KthWrist(
        t=t,
        contact=contact,
        raw=raw,
        wrench=raw - load,
        held_load=raw[:, :3] @ (-np.asarray(WRIST_TRANSFER_AXIS)),
        share=share_1k,
        payload_weight=payload,
        rotation=rotation,
        scale=scale,
        start_s=start,
    )


@dataclass
class KthReplay:
    """What the detector and the policy did on the KTH recording.

    ``times`` (k,) the end of each 20 ms period (s, the observation's clock); ``probabilities``
    (k, 3) the detector's latest (collision, grasp, noise) in that period's observation;
    ``share`` (k,) the load share the policy read (:func:`~handover_gym.policies.scripted.
    partner_share`); ``actions`` every change to a non-continue action as (time, name) (a stop
    latches: the policy sends it every period until a release); ``first_action``
    the first of them or None; ``release_time`` s or None; the KTH instants (s): first touch,
    grip onset, the giver's grip below 2 N.
    """

    times: FloatArray
    probabilities: FloatArray
    share: FloatArray
    actions: list[tuple[float, str]] = field(default_factory=list)
    first_touch_s: float = math.nan
    grip_onset_s: float = math.nan
    giver_offset_s: float = math.nan

    @property
    def first_action(self) -> tuple[float, str] | None:
        """The first non-continue action (time, name), or None."""
        return self.actions[0] if self.actions else None

    @property
    def release_time(self) -> float | None:
        """When the policy released (s), or None."""
        return next((t for t, a in self.actions if a == "RELEASE"), None)

    def peak_grasp(self) -> tuple[float, float, float]:
        """(the highest grasp probability, when, the load share then)."""
        i = int(np.argmax(self.probabilities[:, 1]))
        return float(self.probabilities[i, 1]), float(self.times[i]), float(self.share[i])

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures: the actions, the grasp peak, the check's verdict."""
        p, when, share = self.peak_grasp()
        ok, reasons = check_replay(self)
        gate = np.flatnonzero(self.share >= 0.75)
        at_gate = float(self.probabilities[gate[0], 1]) if gate.size else math.nan
        return {
            "actions": [[round(t, 3), a] for t, a in self.actions],
            "release_time_s": self.release_time,
            "peak_grasp": round(p, 4),
            "peak_grasp_time_s": round(when, 3),
            "peak_grasp_share": round(share, 4),
            "grasp_at_share_0.75": round(at_gate, 4),
            "passes": ok,
            "reasons": reasons,
        }


def _observation(
    w: KthWrist,
    period: slice,
    now: float,
    probabilities: FloatArray,
    phase: str,
    released: bool,
    bounds: tuple[FloatArray, FloatArray],
) -> NDArray[np.float32]:
    """One period's observation, as ``HandOverEnv._observation`` builds it (the gripper's
    opening and the partner's hand are not recorded: 0)."""
    wrench = w.wrench[period]
    obs = np.zeros(OBS_SIZE, dtype=np.float64)
    obs[OBS.wrench] = wrench[-1]
    obs[OBS.wrench_mean] = wrench.sum(axis=0) / wrench.shape[0]
    obs[OBS.force_peak] = float(np.sqrt(np.einsum("ij,ij->i", wrench[:, :3], wrench[:, :3])).max())
    obs[OBS.torque_peak] = float(np.sqrt(np.einsum("ij,ij->i", wrench[:, 3:], wrench[:, 3:])).max())
    obs[OBS.held_load] = w.held_load[period].sum() / wrench.shape[0]
    obs[OBS.payload_weight] = w.payload_weight
    obs[OBS.phase.start + PHASES.index(phase)] = 1.0
    obs[OBS.released] = float(released)
    obs[OBS.time] = now
    obs[OBS.detector] = probabilities
    low, high = bounds
    np.minimum(np.maximum(obs, low, out=obs), high, out=obs)
    return obs.astype(np.float32)


_PHASE_AFTER = {Action.STOP: "stop", Action.RETRACT: "retract"}


def replay_kth(
    policy: Any = None,
    detector: object = None,
    *,
    noise: SensorNoise | None = None,
    seed: int = 0,
    rec: KthRecording | None = None,
    **mapping: Any,
) -> KthReplay:
    """Feed the KTH recording to ``detector`` and ``policy`` as HandOver-v1's wrist would.

    Parameters
    ----------
    policy : object, optional
        A policy with SB3's ``predict`` (default :class:`~handover_gym.policies.scripted.
        DetectorTriggerPolicy` with its defaults).
    detector : str, path or streaming detector, optional
        What the env's ``detector=`` takes (default: the policy's ``env_kwargs()["detector"]``,
        ``"wpt-rvm"`` for the default policy); the env's own loader makes it
        (``envs.handover.own_detector``).
    noise, seed
        The sensor noise (:func:`kth_wrist`).
    rec : KthRecording, optional
        The recording (default the bundled sample).
    **mapping
        ``lever_m``, ``scale``, ``start_s`` of :func:`kth_wrist`.
    """
    policy = DetectorTriggerPolicy() if policy is None else policy
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(f"policy must have a predict method, got {type(policy).__name__}")
    if detector is None:
        kwargs = policy.env_kwargs() if callable(getattr(policy, "env_kwargs", None)) else {}
        detector = kwargs.get("detector") or "wpt-rvm"
    det = own_detector(detector)
    if det is None:
        raise ValueError("replay_kth needs a detector")
    rec = load_kth() if rec is None else rec
    w = kth_wrist(rec, noise, seed, **mapping)
    m = measure_kth(rec)
    bounds = saturation_bounds()
    det.reset()
    if hasattr(policy, "reset"):
        policy.reset()
    n_periods = w.t.shape[0] // PERIOD_SAMPLES
    times, probs, shares = np.empty(n_periods), np.empty((n_periods, 3)), np.empty(n_periods)
    actions: list[tuple[float, str]] = []
    phase, released, last = "track", False, Action.CONTINUE
    for k in range(n_periods):
        period = slice(k * PERIOD_SAMPLES, (k + 1) * PERIOD_SAMPLES)
        det.push(w.wrench[period], float(w.t[period.start]), 1.0 / WRIST_RATE_HZ)
        now = float(w.t[period.stop - 1]) + 1.0 / WRIST_RATE_HZ
        obs = _observation(w, period, now, det.probabilities, phase, released, bounds)
        times[k], probs[k], shares[k] = now, obs[OBS.detector], partner_share(obs)
        action = Action(int(np.asarray(policy.predict(obs, deterministic=True)[0])))
        if action != Action.CONTINUE and action != last:  # a latched stop is sent every period
            actions.append((now, action.name))
            released = released or action == Action.RELEASE
            phase = _PHASE_AFTER.get(action, phase)
        last = action
    return KthReplay(
        times=times,
        probabilities=probs,
        share=shares,
        actions=actions,
        first_touch_s=m.taker_contact_s,
        grip_onset_s=m.taker_onset_s,
        giver_offset_s=m.giver_offset_s,
    )


def check_replay(replay: KthReplay) -> tuple[bool, list[str]]:
    """The check on the real hand-over: no action before the taker's first touch, and a
    release between the taker's grip onset and :data:`RELEASE_LATE_S` after the giver's grip
    fell below 2 N. Returns (passed, the reasons it failed)."""
    reasons = []
    first = replay.first_action
    if first is not None and first[0] < replay.first_touch_s:
        reasons.append(f"{first[1]} at {first[0]:.3f} s, before the first touch")
    late = replay.giver_offset_s + RELEASE_LATE_S
    release = replay.release_time
    if release is None:
        reasons.append("never released")
    elif not replay.grip_onset_s <= release <= late:
        reasons.append(
            f"released at {release:.3f} s, outside [{replay.grip_onset_s:.3f}, {late:.3f}] s"
        )
    return not reasons, reasons


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m handover_gym.evaluation.kth_replay [--detector D] [--seeds N] ...``: the
    replay's figures per noise seed, one JSON line each (the mapping's options as
    :func:`kth_wrist`'s)."""
    import json

    parser = argparse.ArgumentParser(prog="python -m handover_gym.evaluation.kth_replay")
    parser.add_argument("--detector", default="wpt-rvm", help="bundled name or model path")
    parser.add_argument("--seeds", type=int, default=1, help="noise seeds 0..N-1")
    parser.add_argument("--load-share", type=float, default=0.75, help="the policy's gate")
    parser.add_argument("--no-gate", action="store_true", help="the policy without its gate")
    parser.add_argument("--lever-z", type=float, default=PINCH_OFFSET_M[2], help="lever, m")
    parser.add_argument("--twist-deg", type=float, default=0.0, help="turn about the axis")
    parser.add_argument("--start-s", type=float, default=0.0, help="recording starts at, s")
    args = parser.parse_args(list(argv) if argv is not None else None)
    mapping = {
        "lever_m": (0.0, 0.0, args.lever_z),
        "twist_deg": args.twist_deg,
        "start_s": args.start_s,
    }
    try:
        for seed in range(args.seeds):
            gate = None if args.no_gate else args.load_share
            policy = DetectorTriggerPolicy(detector=args.detector, load_share=gate)
            out = replay_kth(policy, seed=seed, **mapping).summary()
            print(json.dumps({"seed": seed, **out}))
    except (ValueError, OSError) as exc:
        print(f"kth_replay: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
