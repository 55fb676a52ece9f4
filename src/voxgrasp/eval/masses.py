"""Published masses of the YCB objects, for the strict judge (:class:`voxgrasp.sim.strict.StrictJudge` ``mass=``).

The table ``voxgrasp/data/ycb_masses.csv`` (name, mass_kg, source) holds the masses of the YCB object list
(ycbbenchmarks.com, ``object-list-Sheet1.pdf``, the list of Calli et al., "The YCB object and model set",
IEEE RAM 2015).  The PDF itself was not reachable from here: the values were read from public code that
transcribes it (the cracker box also from Drake's ``RobotLocomotion/models`` ``ycb/003_cracker_box.sdf``), and
kept where the copies agree.  One copy gives 0.059 kg for the foam brick; three give 0.028 kg, which is used.

Objects without a row have no single published mass: sets and multi-piece objects (cups, marbles, Lego Duplo,
toy-airplane parts, colored wood blocks, the chain, the nine-hole peg test) and the skillet lid (the list gives
the skillet with its lid).  For those the judge sweeps its masses, each at most what the object's volume could
weigh in steel (:attr:`voxgrasp.sim.strict.StrictConfig.max_density`).
"""

from __future__ import annotations

import csv
from functools import lru_cache
from importlib.resources import files

__all__ = ["ycb_masses", "ycb_mass"]


@lru_cache(maxsize=1)
def ycb_masses() -> dict[str, tuple[float, str]]:
    """``{name: (mass_kg, source)}`` of every YCB object with a published mass."""
    text = files("voxgrasp").joinpath("data/ycb_masses.csv").read_text(encoding="utf-8")
    return {r["name"]: (float(r["mass_kg"]), r["source"]) for r in csv.DictReader(text.splitlines())}


def ycb_mass(name: str) -> float | None:
    """The published mass of a YCB object, kg, or ``None`` when none is known."""
    row = ycb_masses().get(name)
    return row[0] if row else None
