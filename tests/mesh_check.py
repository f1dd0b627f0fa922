"""An independent mesh checker for the tests: MeshLab's own tests through pymeshlab (the test extra)."""

import numpy as np
import pymeshlab


def mesh_defects(mesh) -> dict:
    """MeshLab's counts for a mesh (``mpfluids.surface.Mesh``), as a dict of int: the faces,
    the self-intersecting ones, non-manifold edges and vertices, open (boundary) edges and
    degenerate (zero-area) faces."""
    if mesh.n_triangles == 0:
        return dict(self_intersecting_faces=0, non_manifold_edges=0, non_manifold_vertices=0, open_edges=0,
                    degenerate_faces=0, faces=0)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v, face_matrix=f.astype(np.int32)))
    topo = ms.get_topological_measures()
    ms.compute_selection_by_self_intersections_per_face()
    si = int(ms.current_mesh().selected_face_number())
    area2 = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    return dict(self_intersecting_faces=si, non_manifold_edges=int(topo["non_two_manifold_edges"]),
                non_manifold_vertices=int(topo["non_two_manifold_vertices"]), open_edges=int(topo["boundary_edges"]),
                degenerate_faces=int(np.count_nonzero(area2 == 0)), faces=int(f.shape[0]))


def is_valid(defects: dict) -> bool:
    return all(defects[k] == 0 for k in ("self_intersecting_faces", "non_manifold_edges", "non_manifold_vertices",
                                         "open_edges", "degenerate_faces"))
