"""Closest points on a link surface, for the simulator's contact force.

Only what the scripted contact force needs: the closest point of a link's
surface to a given point by brute force over all triangles (vectorised with
numpy) and the outward surface normal there. The surfaces themselves come
from contact_tools.robot (`Robot.mesh`), the tools' one robot loader.
"""

import numpy as np


class TriangleMesh:
    """A closed triangle mesh in a link frame.

    Attributes:
        triangles: (N, 3, 3) float64, vertex coordinates in the link frame, m.
        normals: (N, 3) float64, unit outward face normals (from the vertex
            order, oriented so that the enclosed volume is positive).
    """

    def __init__(self, triangles):
        tri = np.asarray(triangles, dtype=float)
        if tri.ndim != 3 or tri.shape[1:] != (3, 3) or len(tri) == 0:
            raise ValueError("triangles must be a non-empty (N, 3, 3) array")
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        # Signed volume of the closed surface (divergence theorem): negative
        # means the vertex order runs clockwise seen from outside.
        volume = np.einsum("ij,ij->", tri[:, 0], cross) / 6.0
        if volume < 0.0:
            tri = tri[:, [0, 2, 1]]
            cross = -cross
        norm = np.linalg.norm(cross, axis=1)
        keep = norm > 0.0  # degenerate triangles have no normal
        self.triangles = tri[keep]
        self.normals = cross[keep] / norm[keep, None]
        self.volume = abs(volume)

    def closest_point(self, point):
        """Closest point on the surface to `point` (3,), link frame, m.

        Returns:
            (closest (3,), outward unit normal (3,) of the triangle it lies
            on, distance m). Ties go to the lowest triangle index, so the
            answer is reproducible.
        """
        p = np.asarray(point, dtype=float).reshape(3)
        closest = closest_points_on_triangles(p, self.triangles)
        dist2 = np.einsum("ij,ij->i", closest - p, closest - p)
        k = int(np.argmin(dist2))
        return (closest[k].copy(), self.normals[k].copy(), float(np.sqrt(dist2[k])))


def closest_points_on_triangles(p, tri):
    """Closest point to p (3,) on each triangle of tri (N, 3, 3): (N, 3).

    Ericson, Real-Time Collision Detection, 5.1.5, vectorised: the Voronoi
    region of p (vertex, edge or face) is decided per triangle with masks.
    """
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac = b - a, c - a
    ap, bp, cp = p - a, p - b, p - c
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2

    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_face = vb / denom
        w_face = vc / denom
        out = a + ab * v_face[:, None] + ac * w_face[:, None]

        # Edge, then vertex regions override the face answer. The regions
        # are disjoint except on their borders, where the answers agree.
        in_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
        w_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        out = np.where(in_bc[:, None], b + (c - b) * w_bc[:, None], out)
        in_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        w_ac = d2 / (d2 - d6)
        out = np.where(in_ac[:, None], a + ac * w_ac[:, None], out)
        in_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        v_ab = d1 / (d1 - d3)
        out = np.where(in_ab[:, None], a + ab * v_ab[:, None], out)

    in_c = (d6 >= 0) & (d5 <= d6)
    out = np.where(in_c[:, None], c, out)
    in_b = (d3 >= 0) & (d4 <= d3)
    out = np.where(in_b[:, None], b, out)
    in_a = (d1 <= 0) & (d2 <= 0)
    out = np.where(in_a[:, None], a, out)
    return out
