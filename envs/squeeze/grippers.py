"""Gripper specifications for Squeeze-v0: the four hands of the CTU study (section 2.2).

Figures of the study are from its README (``envs/squeeze/data/ctu-squeeze/README.md``); others are
datasheet figures or plausible values, each marked where it is set.

=============  ========================  ==================================================
gripper        control                   channels (rate)
=============  ========================  ==================================================
``2f85``       close at a speed until a  jaw gap (m), motor current (A) (50 Hz)
               force threshold, hold,
               release
``rg6``        close to a force          width (m), force (N) (50 Hz)
               threshold raised step by
               step (cannot record while
               closing continuously)
``softhand``   one motor; waypoints      motor position and current, both scaled to [0, 1]
               (study) or a current      (0-19000 counts, 0-1000 mA) (10 Hz)
               threshold (env)
``barrett``    velocity control of the   8 joint encoders (rad), 3 fingertip torques
               three fingers until they  (N·m), 96 tactile cells (N/cm²): 107 channels
               stall at a force limit    (40 Hz)
=============  ========================  ==================================================
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

__all__ = [
    "BARRETT_CHANNELS",
    "GRIPPERS",
    "GripperSpec",
    "get_gripper",
]

#: The Barrett Hand BH8-282's 107 channels, in recording order: 8 joint encoders (inner and
#: outer joint of fingers 1-3, then the spread of fingers 1 and 2), 3 fingertip torques, then
#: 4 tactile pads of 24 cells (fingers 1-3, palm).
BARRETT_CHANNELS: tuple[str, ...] = (
    *(f"f{i}_{j}" for i in (1, 2, 3) for j in ("inner", "outer")),
    "f1_spread",
    "f2_spread",
    *(f"f{i}_torque" for i in (1, 2, 3)),
    *(f"{pad}_cell{c:02d}" for pad in ("f1", "f2", "f3", "palm") for c in range(24)),
)
BARRETT_UNITS: tuple[str, ...] = ("rad",) * 8 + ("N·m",) * 3 + ("N/cm²",) * 96


@dataclass(frozen=True)
class GripperSpec:
    """Static description of one gripper.

    Attributes
    ----------
    name : str
        ``"2f85"``, ``"rg6"``, ``"softhand"`` or ``"barrett"``.
    control : str
        ``"speed_threshold"`` (2F-85, SoftHand, Barrett) or ``"force_steps"`` (RG6).
    channels : tuple of str
        Channel names (2 for the 2F-85, RG6 and SoftHand; 107 for the Barrett Hand).
    units : tuple of str
        Units of the channels.
    max_opening : float
        Widest gap between the fingers, m.
    speed_range : tuple of float
        Closing speed limits, m/s.
    study_speeds : tuple of float
        The discrete closing speeds of the study, m/s.
    speed_labels : tuple of str
        Names of ``study_speeds`` (thesis's command percentages for the 2F-85).
    force_range : tuple of float
        Reachable force thresholds, N.
    pad_size : tuple of float
        Fingertip contact pad (width, height), m.
    sample_rate : float
        Recording rate of the channels, Hz.
    position_resolution : float
        Quantisation step of channel 0 (its unit).
    effort_resolution : float
        Quantisation step of channel 1 (its unit).
    effort_noise : float
        Standard deviation of the effort channel's noise (its unit).
    effort_per_newton : float
        Effort channel per newton of squeezing force (A/N for currents, 1 for force).
    effort_offset : float
        Effort reading at zero force while moving (no-load current), channel unit.
    stop_latency : float
        Delay between crossing the threshold and the fingers stopping, s.
    series_stiffness : float
        Stiffness of the finger transmission between motor and fingertips, N/m (inf: rigid).
    gap_per_rad : float
        Fingertip-gap change per motor radian (SoftHand) or per inner-joint radian (Barrett),
        m/rad.
    obs_channels : (int, int)
        Channels Squeeze-v0 shows as its observation's "position" and "effort" entries.
    contact_growth : float
        Relative growth of the contact area at full compression (fingers that wrap or curve
        around the object), dimensionless.
    """

    name: str
    control: str
    channels: tuple[str, ...]
    units: tuple[str, ...]
    max_opening: float
    speed_range: tuple[float, float]
    study_speeds: tuple[float, ...]
    speed_labels: tuple[str, ...]
    force_range: tuple[float, float]
    pad_size: tuple[float, float]
    sample_rate: float
    position_resolution: float
    effort_resolution: float
    effort_noise: float
    effort_per_newton: float
    effort_offset: float
    stop_latency: float
    series_stiffness: float = float("inf")
    gap_per_rad: float = 0.0
    obs_channels: tuple[int, int] = (0, 1)
    contact_growth: float = 0.0

    @property
    def n_channels(self) -> int:
        """Number of recorded channels."""
        return len(self.channels)

    @property
    def pad_area(self) -> float:
        """Fingertip pad area, m²."""
        return self.pad_size[0] * self.pad_size[1]

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (for dataset sidecars)."""
        return asdict(self)

    def check_speed(self, speed: float) -> float:
        """Return ``speed`` (m/s) or raise ``ValueError`` naming it if out of range."""
        lo, hi = self.speed_range
        if not (lo * (1 - 1e-9) <= speed <= hi * (1 + 1e-9)):
            raise ValueError(
                f"speed: {speed!r} m/s is outside the {self.name} range [{lo}, {hi}] m/s"
            )
        return float(speed)

    def check_force(self, force: float) -> float:
        """Return ``force`` (N) or raise ``ValueError`` naming it if it cannot be reached."""
        lo, hi = self.force_range
        if not (lo * (1 - 1e-9) <= force <= hi * (1 + 1e-9)):
            raise ValueError(
                f"force_threshold: {force!r} N cannot be reached by {self.name} "
                f"(range [{lo}, {hi}] N)"
            )
        return float(force)


GRIPPERS: dict[str, GripperSpec] = {
    # Robotiq 2F-85 (datasheet: 85 mm stroke, grip force 20-235 N, speed 20-150 mm/s; the
    # thesis measured 1.6, 30, 80 and 131.33 mm/s for the speed commands 0.68 %, 14.45 %,
    # 50.85 % and 100 %). Position register 0-255 over the stroke: 85/255 = 0.33 mm steps;
    # current register in 10 mA. Fingertip pad 22 × 38 mm (standard pad, approximate).
    # Current per newton ≈ 2 mA/N and no-load current ≈ 0.08 A are plausible values (the
    # register reads ≈ 0.5 A near full force), not datasheet figures.
    "2f85": GripperSpec(
        name="2f85",
        control="speed_threshold",
        channels=("position", "current"),
        units=("m", "A"),
        max_opening=0.085,
        speed_range=(0.0016, 0.13133),
        study_speeds=(0.0016, 0.030, 0.080, 0.13133),
        speed_labels=("0.68%", "14.45%", "50.85%", "100%"),
        force_range=(20.0, 235.0),
        pad_size=(0.022, 0.038),
        sample_rate=50.0,
        position_resolution=0.085 / 255.0,
        effort_resolution=0.01,
        effort_noise=0.006,
        effort_per_newton=0.002,
        effort_offset=0.08,
        stop_latency=0.008,
    ),
    # OnRobot RG6 (datasheet: 160 mm stroke, force 25-120 N, speed ≈ 38-160 mm/s, width
    # resolution 0.1 mm, force resolution ≈ 1 N; fingertip ≈ 40 × 20 mm, approximate). It
    # closes to a force threshold; the study raises the threshold step by step.
    "rg6": GripperSpec(
        name="rg6",
        control="force_steps",
        channels=("width", "force"),
        units=("m", "N"),
        max_opening=0.160,
        speed_range=(0.038, 0.160),
        study_speeds=(0.038, 0.080, 0.160),
        speed_labels=("38mm/s", "80mm/s", "160mm/s"),
        force_range=(25.0, 120.0),
        pad_size=(0.040, 0.020),
        sample_rate=50.0,
        position_resolution=1e-4,
        effort_resolution=1.0,
        effort_noise=0.5,
        effort_per_newton=1.0,
        effort_offset=0.0,
        stop_latency=0.02,
    ),
    # qb SoftHand Research (study: one motor, position 0-19000 counts and current 0-1000 mA
    # at 10 Hz, both scaled to [0, 1]; datasheet: closure in ≈ 1.1 s, grasp force up to
    # ≈ 62 N). Fingers wrap the object: wide effective contact (≈ 60 × 40 mm) through a
    # compliant transmission (series stiffness ≈ 1.5 kN/m, plausible value). Channel 0 is the
    # motor's closure (0 open, 1 = 19000 counts: gap 120 mm -> 0); channel 1 the current in
    # units of 1000 mA (≈ 20 mA/N and 50 mA no-load: plausible values).
    "softhand": GripperSpec(
        name="softhand",
        control="speed_threshold",
        channels=("position", "current"),
        units=("1 = 19000 counts", "1 = 1000 mA"),
        max_opening=0.120,
        speed_range=(0.010, 0.110),
        study_speeds=(0.0384, 0.0768),
        speed_labels=("slow (0.8 in 2.5 s)", "fast (0.8 in 1.25 s)"),
        force_range=(5.0, 62.0),
        pad_size=(0.060, 0.040),
        sample_rate=10.0,
        position_resolution=1.0 / 19000.0,
        effort_resolution=0.001,
        effort_noise=0.01,
        effort_per_newton=0.02,
        effort_offset=0.05,
        stop_latency=0.01,
        series_stiffness=1500.0,
        gap_per_rad=0.120,
        contact_growth=1.5,
    ),
    # Barrett Hand BH8-282 (study: three fingers, one fixed in spread, the two others rotating
    # symmetrically about the palm; 8 encoders, 4 actuated joints with TorqueSwitch coupling;
    # 3 fingertip torque sensors ±1 N·m at 0.04 N·m; 96 tactile cells up to 10 N/cm²; 40 Hz;
    # velocity control at 0.6 and 1.2). The object is squeezed between finger 3 and fingers
    # 1 + 2. Gap per inner-joint radian 0.12 m/rad (two fingertips ≈ 60 mm from their inner
    # joints, plausible geometry), so the study's velocities 0.6 and 1.2 rad/s close the gap at
    # 72 and 144 mm/s. Force limit per squeeze 2-20 N (datasheet: ≈ 2 kg active fingertip
    # force). Encoder resolution 1e-4 rad and the torque noise are plausible values.
    "barrett": GripperSpec(
        name="barrett",
        control="speed_threshold",
        channels=BARRETT_CHANNELS,
        units=BARRETT_UNITS,
        max_opening=0.200,
        speed_range=(0.036, 0.180),
        study_speeds=(0.072, 0.144),
        speed_labels=("0.6 rad/s", "1.2 rad/s"),
        force_range=(2.0, 20.0),
        pad_size=(0.025, 0.040),
        sample_rate=40.0,
        position_resolution=1e-4,
        effort_resolution=0.04,
        effort_noise=0.01,
        effort_per_newton=0.03,  # fingertip torque per newton: 30 mm lever, N·m/N
        effort_offset=0.0,
        stop_latency=0.025,
        gap_per_rad=0.12,
        obs_channels=(0, 10),  # finger 1 inner joint, finger 3 fingertip torque
        contact_growth=1.0,
    ),
}


def get_gripper(name: str) -> GripperSpec:
    """Look a gripper up by name; ``ValueError`` naming the argument if it is unknown."""
    try:
        return GRIPPERS[name]
    except KeyError:
        raise ValueError(
            f"gripper: unknown gripper {name!r}; known: {', '.join(GRIPPERS)}"
        ) from None
