"""LAMMPS as the peer code in granstab's performance benchmark.

Times LAMMPS (the PyPI wheel, ``pip install "lammps[mpi]"``) on a given 2D
disk packing in a Lees-Edwards (triclinic) periodic square box, with the same
contact law as granstab: Hertz normal force F_n = delta^1.5, Mindlin
tangential stiffness 2/7 delta^0.5, Coulomb friction mu, no damping.

Two pair styles are supported:

``"granular"``
    ``pair_style granular`` with ``hertz`` normal and ``tangential mindlin``.
    LAMMPS computes F_n = k_n a delta and F_t = -k_t a xi with contact radius
    a = sqrt(R_eff delta), so k_n = 1/sqrt(R_eff) and k_t = (2/7)/sqrt(R_eff),
    set per type pair (one atom type per distinct radius), reproduce
    granstab's law exactly.  This style has no /omp variant.

``"gran/hertz/history"``
    The legacy, faster style.  It computes F_n = Kn delta sqrt(R_eff delta)
    and F_t = -Kt sqrt(R_eff delta) xi with ONE global Kn, Kt, so F_n =
    delta^1.5 cannot hold for every type pair.  Kn is chosen to minimise the
    largest relative error over the type pairs present
    (Kn = 2 / (min sqrt(R_eff) + max sqrt(R_eff))); for radii 0.5/0.7 that is
    +-8.4 % (see ``normal_force_prefactors``).  Kt = 2/7 Kn keeps the
    tangential/normal stiffness ratio of granstab.

The PyPI wheel's liblammps.so needs libmpi.so.12 from the ``mpich`` wheel,
which lands in ``<prefix>/lib`` -- not on the loader path.  Instead of
re-exec'ing with LD_LIBRARY_PATH, we locate that file through the ``mpich``
distribution's file list and dlopen it with RTLD_GLOBAL before liblammps is
loaded; the dynamic loader then resolves liblammps' NEEDED entry to the
already-loaded library, so LAMMPS runs in this process.

Run ``python benchmarks/lammps_peer.py --n 10000`` for a smoke-test timing.
"""

import argparse
import ctypes
import functools
import importlib.metadata
import os
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

STYLES = ("granular", "gran/hertz/history")
_MPI_SONAME = "libmpi.so.12"
# Every type pair needs its own pair_coeff; many radii would mean many types.
_MAX_TYPES = 8
_LMP_ARGS = ["-log", "none", "-screen", "none", "-nocite"]


def _find_libmpi():
    """Path of the mpich wheel's libmpi.so.12, or None."""
    try:
        files = importlib.metadata.files("mpich") or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    for f in files:
        if f.name == _MPI_SONAME:
            return os.path.realpath(f.locate())
    candidate = os.path.join(sys.prefix, "lib", _MPI_SONAME)
    return candidate if os.path.exists(candidate) else None


@functools.cache
def _lammps_module():
    """The imported ``lammps`` module if a LAMMPS instance can be created, else None."""
    libmpi = _find_libmpi()
    try:
        if libmpi is not None:
            ctypes.CDLL(libmpi, mode=ctypes.RTLD_GLOBAL)
        import lammps

        # `import lammps` succeeds even without libmpi; liblammps is only
        # dlopen'ed when an instance is created, so probe with one.
        lammps.lammps(cmdargs=_LMP_ARGS).close()
    except (ImportError, OSError):
        return None
    return lammps


def lammps_available() -> bool:
    """True if LAMMPS can be imported and instantiated in this process."""
    return _lammps_module() is not None


def reduce_strain(gamma):
    """Lees-Edwards strain modulo 1, shifted into [-0.5, 0.5) (LAMMPS' tilt limit)."""
    return (gamma + 0.5) % 1.0 - 0.5


def wrap_positions(positions, box, xy):
    """Map positions into the triclinic cell with edges (L, 0) and (xy, L)."""
    pos = np.asarray(positions, dtype=float)
    sy = pos[:, 1] / box
    sx = (pos[:, 0] - xy * sy) / box
    sx %= 1.0
    sy %= 1.0
    return np.column_stack((box * sx + xy * sy, box * sy))


def count_contacts(positions, radii, box, xy):
    """Number of overlapping pairs in the Lees-Edwards periodic box.

    cKDTree only knows orthogonal periodicity, so x is periodic in the tree
    and the y-periodicity (whose images are shifted by the tilt xy) is
    represented by ghost copies of the particles near the top and bottom.
    """
    radii = np.asarray(radii, dtype=float)
    pos = wrap_positions(positions, box, xy)
    cut = 2.0 * radii.max()
    low = np.flatnonzero(pos[:, 1] < cut)
    high = np.flatnonzero(pos[:, 1] >= box - cut)
    idx = np.concatenate((np.arange(len(pos)), low, high))
    x = np.concatenate((pos[:, 0], pos[low, 0] + xy, pos[high, 0] - xy)) % box
    y = np.concatenate((pos[:, 1], pos[low, 1] + box, pos[high, 1] - box)) + cut
    # A y period far beyond the ghost layer, so the tree never wraps in y.
    tree = cKDTree(np.column_stack((x, y)), boxsize=(box, 2.0 * (box + 3.0 * cut)))
    pairs = tree.query_pairs(cut, output_type="ndarray")
    a, b = pairs[:, 0], pairs[:, 1]
    dx = x[a] - x[b]
    dx -= box * np.round(dx / box)
    dy = y[a] - y[b]
    i, j = idx[a], idx[b]
    hit = (dx * dx + dy * dy < (radii[i] + radii[j]) ** 2) & (i != j)
    # A pair across the y boundary is found twice (once per ghost copy).
    keys = np.unique(np.minimum(i[hit], j[hit]) * len(pos) + np.maximum(i[hit], j[hit]))
    return int(keys.size)


def _type_pairs(type_radii):
    """(i, j, R_eff) for every LAMMPS type pair i <= j (types are 1-based)."""
    return [
        (i + 1, j + 1, ri * rj / (ri + rj))
        for i, ri in enumerate(type_radii)
        for j, rj in enumerate(type_radii)
        if i <= j
    ]


def _hertz_history_kn(type_radii):
    """Global Kn of gran/hertz/history minimising the worst |F_n/delta^1.5 - 1|."""
    roots = [np.sqrt(r_eff) for _, _, r_eff in _type_pairs(type_radii)]
    return 2.0 / (min(roots) + max(roots))


def normal_force_prefactors(style, type_radii):
    """F_n / delta^1.5 that ``style`` gives for each type pair: {(i, j): value}."""
    pairs = _type_pairs(type_radii)
    if style == "granular":
        return {(i, j): 1.0 for i, j, _ in pairs}
    kn = _hertz_history_kn(type_radii)
    return {(i, j): kn * np.sqrt(r_eff) for i, j, r_eff in pairs}


def _pair_commands(style, type_radii, mu):
    if style == "granular":
        cmds = ["pair_style granular"]
        for i, j, r_eff in _type_pairs(type_radii):
            kn = 1.0 / np.sqrt(r_eff)
            kt = (2.0 / 7.0) / np.sqrt(r_eff)
            # hertz k_n damping_coeff; mindlin k_t x_gamma_t mu. Zero damping
            # coefficients switch damping off in both directions.
            cmds.append(f"pair_coeff {i} {j} hertz {kn:.17g} 0.0 tangential mindlin {kt:.17g} 0.0 {mu:.17g}")
        return cmds
    if style == "gran/hertz/history":
        kn = _hertz_history_kn(type_radii)
        kt = 2.0 / 7.0 * kn
        # Kn Kt gamma_n gamma_t xmu dampflag
        return [
            f"pair_style gran/hertz/history {kn:.17g} {kt:.17g} 0.0 0.0 {mu:.17g} 0",
            "pair_coeff * *",
        ]
    raise ValueError(f"unknown style {style!r}; expected one of {STYLES}")


def _write_data(path, pos, types, radii, box, xy, ntypes):
    header = (
        "granstab benchmark packing\n\n"
        f"{len(pos)} atoms\n{ntypes} atom types\n\n"
        f"0 {box:.17g} xlo xhi\n0 {box:.17g} ylo yhi\n-0.5 0.5 zlo zhi\n"
        f"{xy:.17g} 0 0 xy xz yz\n\nAtoms # sphere\n"
    )
    n = len(pos)
    # Columns: id type diameter density x y z.  The density is a placeholder:
    # LAMMPS turns it into a mass with the 3D sphere volume even in 2D, so
    # the masses are written into rmass directly after read_data.
    table = np.column_stack((np.arange(1, n + 1), types, 2.0 * radii, np.ones(n), pos, np.zeros(n)))
    np.savetxt(path, table, fmt="%d %d %.17g %g %.17g %.17g %g", header=header, comments="")


def time_lammps(
    positions,
    radii,
    box,
    gamma,
    style,
    nsteps=200,
    dt=0.01,
    threads=1,
    mu=0.5,
    masses=None,
    skin=0.2,
    repeats=1,
) -> dict:
    """Wall-clock time per step of LAMMPS on a static 2D disk packing.

    Velocities start at zero; after a 10-step warm-up the loop time of
    ``run nsteps`` (LAMMPS' own "Loop time", which excludes run setup) is
    measured (the best of ``repeats`` such runs).  threads == 1 runs the plain styles; with threads > 1 the
    OPENMP package is used (``package omp`` + ``suffix omp``); ``omp_pair``
    tells whether ``style`` has an /omp variant (if not, only neighbour lists
    and integration are threaded and the pair force runs serially).
    """
    lammps = _lammps_module()
    if lammps is None:
        raise RuntimeError("LAMMPS is not available (pip install 'lammps[mpi]')")
    positions = np.asarray(positions, dtype=float)
    radii = np.asarray(radii, dtype=float)
    n = len(positions)
    masses = np.ones(n) if masses is None else np.broadcast_to(np.asarray(masses, float), (n,))
    type_radii, types = np.unique(radii, return_inverse=True)
    if len(type_radii) > _MAX_TYPES:
        raise ValueError(f"{len(type_radii)} distinct radii; at most {_MAX_TYPES} supported")
    pair_cmds = _pair_commands(style, type_radii, mu)
    xy = reduce_strain(gamma) * box
    pos = wrap_positions(positions, box, xy)

    lmp = lammps.lammps(cmdargs=_LMP_ARGS)
    try:
        omp_pair = lmp.has_style("pair", style + "/omp")
        with tempfile.TemporaryDirectory() as tmp:
            data = os.path.join(tmp, "packing.data")
            _write_data(data, pos, types + 1, radii, box, xy, len(type_radii))
            if threads > 1:
                # Must precede the style definitions for the suffix to apply.
                lmp.commands_list([f"package omp {threads}", "suffix omp"])
            lmp.commands_list(
                [
                    "units lj",
                    "dimension 2",
                    "boundary p p p",
                    "atom_style sphere",
                    f"read_data {data}",
                ]
            )
        ids = lmp.numpy.extract_atom("id")
        lmp.numpy.extract_atom("rmass")[:] = masses[ids - 1]
        lmp.commands_list(
            pair_cmds
            + [
                # the same Verlet skin as granstab's default, so both lists hold the same pairs
                f"neighbor {skin:.17g} bin",
                "neigh_modify delay 0 every 1 check yes",
                # Granular pair styles need ghost-atom velocities.
                "comm_modify vel yes",
                "fix integrate all nve/sphere disc",
                "fix planar all enforce2d",
                f"timestep {dt:.17g}",
                # `cpu` is the wall-clock time since the start of the run loop.
                "thermo_style custom step cpu",
                f"thermo {nsteps}",
                "run 10",
            ]
        )
        # best of `repeats` timed runs (shared machines are noisy)
        seconds = float("inf")
        for _ in range(max(1, repeats)):
            lmp.command(f"run {nsteps}")
            seconds = min(seconds, lmp.last_thermo()["CPU"])
        version = lmp.version()
    finally:
        lmp.close()

    return dict(
        seconds_per_step=seconds / nsteps,
        ns_per_particle_step=seconds / nsteps / n * 1e9,
        natoms=n,
        ncontacts=count_contacts(positions, radii, box, xy),
        style=style,
        threads=threads,
        omp_pair=omp_pair,
        lammps_version=version,
    )


def random_packing(n, phi=0.88, seed=0):
    """Random (overlapping) 50:50 binary disks r = 0.5 / 0.7 at area fraction phi."""
    rng = np.random.default_rng(seed)
    radii = np.where(np.arange(n) % 2 == 0, 0.5, 0.7)
    box = np.sqrt(np.pi * np.sum(radii**2) / phi)
    return rng.uniform(0.0, box, size=(n, 2)), radii, box


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10000, help="number of disks")
    parser.add_argument("--nsteps", type=int, default=200)
    parser.add_argument("--gamma", type=float, default=0.1, help="Lees-Edwards strain")
    args = parser.parse_args(argv)
    if not lammps_available():
        sys.exit("LAMMPS is not available (pip install 'lammps[mpi]')")
    positions, radii, box = random_packing(args.n)
    print(f"N={args.n} L={box:.3f} gamma={args.gamma} nsteps={args.nsteps}")
    print(f"{'style':<20} {'threads':>7} {'omp pair':>8} {'ns/(particle step)':>19} {'contacts':>9}")
    for style in STYLES:
        for threads in (1, 2):
            r = time_lammps(positions, radii, box, args.gamma, style, args.nsteps, threads=threads)
            print(
                f"{style:<20} {threads:>7} {r['omp_pair']!s:>8} {r['ns_per_particle_step']:>19.1f} {r['ncontacts']:>9}"
            )
    print(f"LAMMPS version {r['lammps_version']}")


if __name__ == "__main__":
    main()
