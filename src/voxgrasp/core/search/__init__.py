"""The candidate search (paper §IV.C): every surface voxel P1 and hand rotation ξ, one pad on P1,
closed along -n until the other pad meets the object (see :mod:`voxgrasp.core.search.kernel`).

Closing axes.  Surface voxels whose normals fall in the same direction bin
(``axis_bin_deg``, 2° by default) share one closing axis, their mean normal:
the columns are built once per bin, and each P1's pad is centred on the
centre of its own column.  On a flat face all voxels share the face normal
exactly; on curved faces the axis used differs from P1's own normal by at
most about a degree.

Rotations ξ are measured from the approach direction closest to straight
down (``-z`` projected onto the pad plane), so a top-down approach is always
one of the rotations tried.

Definitions the kernel computes exactly (its oracle, :mod:`voxgrasp.core.search.reference`,
spells every one out): a voxel's cell is its lateral coordinates over the voxel edge, rounded;
a cell's footprint weight is the fraction of an 8 × 8 grid of sample points in it that lie in the
pad rectangle; the palm's sweep is the cells whose centres it covers.  Where a candidate fails
several tests, the first in this order is reported: unreliable normal; P1's own column deeper
than the opening (too wide, for every ξ); the fingers below the support plane for every pad depth
P1's column allows (support, decided before the footprint is read); blocked; too wide; support;
normals; small contact; collision; surface clearance.
"""

from voxgrasp.core.search.candidates import Candidates
from voxgrasp.core.search.config import REASON_KEYS, REASONS, SearchConfig
from voxgrasp.core.search.geometry import closing_basis, level_normals
from voxgrasp.core.search.candidate_search import search_candidates

__all__ = ["SearchConfig", "Candidates", "REASONS", "REASON_KEYS", "search_candidates", "closing_basis", "level_normals"]
