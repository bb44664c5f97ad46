"""Catalogue of the soft objects squeezed in Squeeze-v0: the CTU study's own objects and foams.

Three object sets, read from the tables bundled in ``envs/squeeze/data/ctu-squeeze/`` (copied
from the study, M. Pliska, bachelor's thesis, CTU Prague 2021; its Tables 2.1-2.3 come from
M. Mareš's bachelor's thesis; see that folder's ``README.md``):

* ``"everyday"``: the 9 ordinary objects of Table 2.1 (``objects.tsv``: description, label,
  dimensions). The source gives no stiffness for them: ``everyday_model.tsv`` is our
  calibration (what each object is taken to be, its equivalent CV40, density and curve shape),
  marked as such in that file;
* ``"foams"``: the 20 polyurethane foams of Table 2.2 (``foams.tsv``: maker type, dimensions,
  density, CV40);
* ``"foams6"``: the 6-foam subset of Table 2.3 (``foams6.tsv``).

The squeeze axis of a foam is its thickness (37-50 mm; the other two sides are 100-125 mm,
longer than the 2F-85's 85 mm stroke). Foams of the V and GV types are memory foams (the
source's README). The stress-strain shape parameters of a foam (plateau slope, densification
weight, relaxation) are derived from its type and density (rules in :func:`_foam`), not
measured.

CV40 (ISO 3386-1): the compressive stress at 40 % compression of a sample between plates
larger than the sample, at about 100 mm/min.

>>> [o.name for o in object_set("foams6")]
['V4515', 'NF2140', 'RL5045', 'RP1725', 'RP30048', 'RP50080']
>>> get_object("ycb_object").label, get_object("ycb_object").size
('ybcube', (0.05, 0.075, 0.05))
"""

from __future__ import annotations

import csv
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "ALL_OBJECTS",
    "EVERYDAY_TABLE",
    "FOAM_TABLE",
    "OBJECT_SETS",
    "SoftObject",
    "get_object",
    "object_set",
]

#: Folder of the study's tables inside the package.
TABLE_DIR = Path(__file__).resolve().parent / "data" / "ctu-squeeze"
#: Density of solid polyurethane, kg/m³ (Gibson & Ashby, *Cellular Solids*, Table 4.1).
SOLID_PU_DENSITY = 1200.0
#: Smallest densification strain used. The rebonded foams RP27045 / RP30048 / RP50080 of
#: Table 2.2 are 270-500 kg/m³, for which Gibson & Ashby's open-cell rule gives 0.42-0.69; but
#: their CV40 of 4.5-8 kPa says they are far from lock-up at 40 %, so the rule (made for
#: open-cell foams of relative density < 0.3) is capped here.
MIN_DENSIFICATION_STRAIN = 0.7
#: The density rules of :func:`_foam` were set for 15-60 kg/m³ conventional foams; denser
#: (rebonded) foams use this density in them.
SHAPE_DENSITY_CAP = 60.0


@dataclass(frozen=True)
class SoftObject:
    """One squeezable object and the parameters of its lumped deformation model.

    Attributes
    ----------
    name : str
        Unique name (foams: maker type, ``"GV5030"``; ordinary objects: from the source's
        description, ``"yellow_cube"``).
    kind : str
        ``"foam"`` or ``"everyday"``.
    size : tuple of float
        (width along the squeeze axis, depth, height), m.
    density : float
        Bulk density, kg/m³.
    cv40_kpa : float
        Compression stress value at 40 % compression (ISO 3386-1), kPa. For everyday objects
        an equivalent value (our calibration), kPa.
    memory : bool
        Viscoelastic "memory" foam (V and GV types): large, slow stress relaxation.
    plateau_slope : float
        Relative slope of the stress plateau (dimensionless, per unit strain).
    densification : float
        Weight of the densification term (dimensionless).
    yield_strain : float
        Strain scale of the initial linear-elastic region (dimensionless).
    relax_fraction : float
        Fraction of the instantaneous stress that relaxes (Maxwell branch strength).
    relax_time : float
        Maxwell branch time constant, s.
    max_force : float
        Squeezing force above which the object is considered damaged/overloaded, N (reward
        cost in Squeeze-v0).
    label : str
        The study's label (two ordinary objects share ``"ybcube"`` in the source).
    description : str
        The study's description of the object (ordinary objects) or ``"<type> foam"``.
    source : str
        Where the row comes from (table and file).
    """

    name: str
    kind: str
    size: tuple[float, float, float]
    density: float
    cv40_kpa: float
    memory: bool = False
    plateau_slope: float = 0.35
    densification: float = 0.35
    yield_strain: float = 0.06
    relax_fraction: float = 0.08
    relax_time: float = 0.6
    max_force: float = 60.0
    label: str = ""
    description: str = ""
    source: str = ""

    @property
    def width(self) -> float:
        """Size along the squeeze axis, m."""
        return self.size[0]

    @property
    def densification_strain(self) -> float:
        """Lock-up strain ε_D = 1 − 1.4 ρ/ρ_s (Gibson & Ashby, *Cellular Solids*, eq. 5.39).

        Never below :data:`MIN_DENSIFICATION_STRAIN` (see there).
        """
        return max(1.0 - 1.4 * self.density / SOLID_PU_DENSITY, MIN_DENSIFICATION_STRAIN)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (for dataset sidecars)."""
        return asdict(self)


def _read_table(name: str) -> list[dict[str, str]]:
    """Rows of one bundled tab-separated table, as dicts of strings."""
    text = (TABLE_DIR / name).read_text(encoding="utf-8")
    return list(csv.DictReader(text.splitlines(), delimiter="\t"))


def _dims_mm(text: str) -> tuple[float, float, float]:
    """``"118x120x40"`` -> (118.0, 120.0, 40.0)."""
    parts = [float(v) for v in text.split("x")]
    if len(parts) != 3:
        raise ValueError(f"dimensions: expected AxBxC in mm, got {text!r}")
    return parts[0], parts[1], parts[2]


def _foam(row: dict[str, str]) -> SoftObject:
    """A foam row of Table 2.2 and the model parameters derived from its type and density."""
    name = row["type"]
    dims = sorted(_dims_mm(row["dimensions_mm"]))
    size = (dims[0] / 1e3, dims[2] / 1e3, dims[1] / 1e3)  # squeeze across the thickness
    density = float(row["density_kg_m3"])
    cv40 = float(row["cv40_kpa"])
    memory = name.startswith(("V", "GV"))
    rho = min(density, SHAPE_DENSITY_CAP)
    # Memory (viscoelastic) foams: large, slow relaxation (a fast squeeze reads ≈ 1.6-1.8× the
    # equilibrium stress, which then decays over seconds, typical of visco PU); others relax
    # ≈ 5-10 % within a second.
    relax_fraction = 0.6 + 0.2 * (rho - 45.0) / 10.0 if memory else 0.05 + 0.001 * rho
    relax_time = 1.0 + 0.02 * rho if memory else 0.4 + 0.005 * rho
    # Rebonded (RP) foams are stiffer in the plateau than cut conventional foams.
    plateau = 0.6 if name.startswith("RP") and density > 100 else 0.25 + 0.004 * rho
    # Denser foams stiffen earlier (Gibson & Ashby: ε_D falls with relative density).
    densification = 0.25 + 0.006 * rho
    yield_strain = 0.09 if memory else 0.05 + 0.0005 * rho
    # Overload limit for the reward's force cost (a choice, not a thesis figure): stiffer
    # foams tolerate more; 34-73 N over the CV40 range.
    max_force = 25.0 + 6.0 * cv40
    return SoftObject(
        name=name,
        kind="foam",
        size=size,
        density=density,
        cv40_kpa=cv40,
        memory=memory,
        plateau_slope=plateau,
        densification=densification,
        yield_strain=yield_strain,
        relax_fraction=relax_fraction,
        relax_time=relax_time,
        max_force=max_force,
        label=name,
        description=f"{name} polyurethane foam, {row['dimensions_mm']} mm",
        source="CTU thesis Table 2.2 (foams.tsv)",
    )


def _everyday(row: dict[str, str], model: dict[str, str]) -> SoftObject:
    """An ordinary object of Table 2.1 with our calibration (everyday_model.tsv)."""
    dims = _dims_mm(row["dimensions_mm"])
    axis = float(model["squeeze_axis_mm"])
    rest = sorted(dims)
    if axis in rest:
        rest.remove(axis)
    else:
        raise ValueError(f"everyday_model.tsv: squeeze axis {axis} mm is not a side of {dims}")
    name = row["description"].lower().replace(" ", "_")
    return SoftObject(
        name=name,
        kind="everyday",
        size=(axis / 1e3, rest[1] / 1e3, rest[0] / 1e3),
        density=float(model["density_kg_m3"]),
        cv40_kpa=float(model["cv40_kpa"]),
        memory=model["memory"] == "1",
        plateau_slope=float(model["plateau_slope"]),
        yield_strain=float(model["yield_strain"]),
        relax_fraction=float(model["relax_fraction"]),
        relax_time=float(model["relax_time_s"]),
        max_force=float(model["max_force_n"]),
        label=row["label"],
        description=row["description"],
        source="CTU thesis Table 2.1 (objects.tsv); stiffness: our calibration "
        f"(everyday_model.tsv: {model['basis']})",
    )


def _everyday_table() -> tuple[SoftObject, ...]:
    models = {r["description"]: r for r in _read_table("everyday_model.tsv")}
    return tuple(_everyday(r, models[r["description"]]) for r in _read_table("objects.tsv"))


#: The 20 polyurethane foams (Table 2.2), in the table's order (= label order).
FOAM_TABLE: tuple[SoftObject, ...] = tuple(_foam(r) for r in _read_table("foams.tsv"))

#: The 6-foam subset (Table 2.3).
FOAM6_NAMES: tuple[str, ...] = tuple(r["type"] for r in _read_table("foams6.tsv"))

#: The 9 ordinary objects (Table 2.1), in the table's order.
EVERYDAY_TABLE: tuple[SoftObject, ...] = _everyday_table()

ALL_OBJECTS: dict[str, SoftObject] = {o.name: o for o in FOAM_TABLE + EVERYDAY_TABLE}

#: Object set name -> object names, in label order.
OBJECT_SETS: dict[str, tuple[str, ...]] = {
    "everyday": tuple(o.name for o in EVERYDAY_TABLE),
    "foams": tuple(o.name for o in FOAM_TABLE),
    "foams6": FOAM6_NAMES,
}


def get_object(name: str) -> SoftObject:
    """Look an object up by name; ``ValueError`` naming the argument if it is unknown."""
    try:
        return ALL_OBJECTS[name]
    except KeyError:
        raise ValueError(
            f"object: unknown object {name!r}; known: {', '.join(sorted(ALL_OBJECTS))}"
        ) from None


def object_set(name: str) -> tuple[SoftObject, ...]:
    """Objects of a named set (``"everyday"``, ``"foams"``, ``"foams6"``), in label order."""
    if name not in OBJECT_SETS:
        raise ValueError(
            f"object_set: unknown object set {name!r}; known: {', '.join(OBJECT_SETS)}"
        )
    return tuple(ALL_OBJECTS[n] for n in OBJECT_SETS[name])
