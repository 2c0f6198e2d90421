"""Test meshes shared by the metrics and containment tests."""

import numpy as np

from cellshrink.geometry import icosphere as unit_icosphere


def icosphere(level, radius=1.0):
    """Icosphere of the package's geometry module scaled to ``radius``."""
    v, f = unit_icosphere(level)
    return v * radius, f


def voxel_mesh(filled, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0)):
    """Closed outward surface of a boolean voxel grid (unit cells scaled by spacing)."""
    filled = np.asarray(filled, bool)
    pad = np.pad(filled, 1)
    quads, normals = [], []
    for idx in zip(*np.nonzero(filled)):
        i, j, k = idx
        for ax in range(3):
            for s in (-1, 1):
                nb = [i + 1, j + 1, k + 1]
                nb[ax] += s
                if pad[tuple(nb)]:
                    continue
                o = np.array(idx, float)
                o[ax] += 1.0 if s > 0 else 0.0
                u = np.zeros(3); u[(ax + 1) % 3] = 1
                w = np.zeros(3); w[(ax + 2) % 3] = 1
                quads.append([o, o + u, o + u + w, o + w])
                nrm = np.zeros(3); nrm[ax] = s
                normals.append(nrm)
    q = np.array(quads)  # (Q,4,3)
    nq = np.array(normals)
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    nt = np.concatenate([nq, nq])
    cr = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    flip = np.einsum("ij,ij->i", cr, nt) < 0
    tris[flip] = tris[flip][:, ::-1]
    verts, inv = np.unique(tris.reshape(-1, 3), axis=0, return_inverse=True)
    faces = inv.reshape(-1, 3).astype(np.int64)
    return verts * np.asarray(spacing) + np.asarray(origin), faces


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q
