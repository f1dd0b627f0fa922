"""The dam-break blocks shared by bench_sph.py and the SPlisHSPlasH peer script (one rule,
so both solvers get the same particles)."""


def block_dims(n_per_block: int):
    """Lattice counts of one dam-break block.

    Parameters
    ----------
    n_per_block : int
        Particles wanted in the block.

    Returns
    -------
    tuple of 3 int
        (nx, ny, nz) with ny ~ 1.25 nx (ny up in the peer, z in ours), nx = nz, nx ny nz ~ n_per_block.
    """
    presets = {10000: (20, 25, 20), 25000: (25, 40, 25), 63000: (36, 50, 35)}
    if n_per_block in presets:
        return presets[n_per_block]
    nx = max(2, round((n_per_block / 1.25) ** (1 / 3)))
    ny = max(2, round(n_per_block / (nx * nx)))
    return nx, ny, nx
