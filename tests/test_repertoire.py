"""Repertoire (issue 9, item 2): matched gaits vary continuously, nearest-neighbour basins
agree with the direct method, tipping rows sum to 1, a resumed build equals a fresh one."""

import numpy as np
import pytest

from qcmotion.control import RepertoireSpec, build_repertoire, load_repertoire
from qcmotion.control.gaits import FEATURES, gait_from
from qcmotion.control.sampling import draw_samples, label_direct
from qcmotion.core.simulate import Solver
from qcmotion.core.system import InputError
from qcmotion.models import get_model

TONIC = (0.6, 0.8, 1.0)
SLOPE = (0.0, 0.01)


@pytest.fixture(scope="module")
def walker():
    return get_model("walker-cpg")


@pytest.fixture(scope="module")
def rep(walker, tmp_path_factory):
    spec = RepertoireSpec(grid=(("osc.tonic", TONIC), ("slope", SLOPE)), basin_n=24)
    out = tmp_path_factory.mktemp("rep") / "rep.zarr"
    return build_repertoire(walker, spec, out, progress=False, workers=1)


def _derivative(walker, rep, i, name, h):
    """|dF/d name| of every feature of set i's attractor 0, central difference at h."""
    att = rep.attractors(i)[0]
    vals = []
    for s in (-1, 1):
        pd = walker.param_dict({**rep.params(i), name: rep.params(i)[name] + s * h})
        g = gait_from(walker, pd, att.z)
        assert g is not None and np.max(np.abs(g.z - att.z)) < 0.1
        vals.append(np.array([g.features[f] for f in FEATURES]))
    return np.abs(vals[1] - vals[0]) / (2 * h)


def test_matched_features_vary_continuously(walker, rep):
    """Between neighbouring sets one gait's features change by at most 1.5 x the grid
    step x the larger measured local derivative (mean value theorem, with room for the
    derivative to vary by half over a step); a jump to another gait would be O(1), not
    O(step)."""
    worst = 0.0
    for i in range(rep.n_sets):
        for j in rep.spec.neighbours(i):
            if j < i:
                continue
            a, b = rep.attractors(i), rep.attractors(j)
            assert a and b, "walker-cpg walks at every set of this grid"
            assert a[0].id == b[0].id == 0
            name = next(n for n in rep.names if rep.params(i)[n] != rep.params(j)[n])
            step = abs(rep.params(j)[name] - rep.params(i)[name])
            h = step / 20
            bound = 1.5 * step * np.maximum(_derivative(walker, rep, i, name, h),
                                            _derivative(walker, rep, j, name, h)) + 1e-9
            jump = np.abs(np.array([b[0].features[f] - a[0].features[f] for f in FEATURES]))
            ratio = jump / bound
            print(f"sets {i}->{j} ({name} +{step:g}): jump/bound "
                  + " ".join(f"{f}={r:.2f}" for f, r in zip(FEATURES, ratio, strict=True)))
            assert np.all(jump <= bound)
            worst = max(worst, float(ratio.max()))
    print(f"largest jump / bound: {worst:.2f}")


def test_labels_agree_with_direct_method(walker, rep):
    """Fresh states drawn like the samples (another seed, off the sample grid): the
    nearest-neighbour label (k = 5 of 576 samples per set) against the direct method under
    the same set. The k-NN error lives near the basin boundaries and falls with the sample
    density (measured on this grid: 0.81 agreement at 144 samples, 0.88-0.91 at 576), so
    the threshold is 0.85 at 576, and above the majority-class rate: the labels must carry
    the basin's shape, not only its size (guessing the commoner label scores that rate)."""
    ds = rep.ds
    pool = ds["att_z"].values[ds["att_stable"].values == 1]
    cols = tuple(walker.section.free.index(c) for c in rep.spec.basin_coords)
    import json

    box = json.loads(ds.attrs["basin_box"])
    Z = draw_samples(pool, cols, box, 12, seed=123)
    jitter = np.random.default_rng(7).uniform(-0.5, 0.5, (len(Z), 2))
    widths = np.array([b[1] - b[0] for b in box]) / 12
    Z[:, cols] += jitter * widths  # off the sample grid
    spec = rep.spec
    solver = Solver(rtol=spec.basin_rtol, atol=spec.basin_rtol / 100)
    scale = ds["scale"].values
    for i in (0, rep.n_sets - 1):
        p = walker.param_vector(rep.params(i))
        targets = np.array([a.z for a in rep.attractors(i) if a.stable])
        truth = label_direct(walker, p, Z, targets, scale, spec.tol, spec.max_steps, solver)
        nn = np.array([rep.label(i, z) for z in Z])
        agree = float(np.mean(nn == truth))
        major = max(float(np.mean(truth == v)) for v in np.unique(truth))
        print(f"set {i} {rep.params(i)}: NN vs direct agreement {agree:.3f} "
              f"(majority rate {major:.3f}, {len(Z)} fresh states)")
        assert agree >= 0.85 and agree > major


def test_tipping_rows_sum_to_one(rep):
    """Rows are distributions; a set's own attractor-0 samples all end at its attractor 0
    (they are labelled so by the same direct method)."""
    T = rep.tipping
    assert T.shape == (rep.n_sets, rep.n_sets, rep.spec.max_attractors + 1)
    assert np.all(T >= 0)
    np.testing.assert_allclose(T.sum(axis=2), 1.0, rtol=0, atol=1e-12)
    for a in range(rep.n_sets):
        assert T[a, a, 0] == 1.0
    print("tipping to attractor 0 (rows: from set):\n", np.round(T[:, :, 0], 2))


def _interrupt_after(phase, k):
    def progress(ph, done, total):
        if ph == phase and done >= k:
            raise KeyboardInterrupt

    return progress


@pytest.mark.parametrize("phase", ["search", "continue", "basins"])
def test_resumed_build_equals_fresh(walker, tmp_path, phase):
    """Interrupt a build after one set of a phase, resume it (the basin phase on two worker
    processes, the others in this process: spawning pools is slow here), and compare with
    a fresh build in this process: every variable and attribute is equal, bit for bit."""
    spec = RepertoireSpec(grid=(("osc.tonic", (0.8, 1.0, 1.2)),), basin_n=5)
    fresh = build_repertoire(walker, spec, tmp_path / "fresh.zarr", progress=False,
                             workers=1)
    out = tmp_path / "resumed.zarr"
    with pytest.raises(KeyboardInterrupt):
        build_repertoire(walker, spec, out, progress=_interrupt_after(phase, 1), workers=1)
    assert not out.exists() and (tmp_path / ".resumed.zarr.partial").exists()
    resumed = build_repertoire(walker, spec, out, progress=False,
                               workers=2 if phase == "basins" else 1)
    again = load_repertoire(out)
    assert not (tmp_path / ".resumed.zarr.partial").exists()
    for name in fresh.ds.variables:
        np.testing.assert_array_equal(again.ds[name].values, fresh.ds[name].values,
                                      err_msg=name)
        np.testing.assert_array_equal(resumed.ds[name].values, fresh.ds[name].values)
    assert again.ds.attrs == fresh.ds.attrs
    print(f"interrupted in {phase} after 1 set, resumed: {len(fresh.ds.variables)} "
          "variables equal bit for bit")


def test_finished_store_reused_and_other_refused(walker, tmp_path):
    """A finished store of the same spec is reused (nothing recomputed); another spec on it
    is refused unless overwrite."""
    path = tmp_path / "r.zarr"
    spec = RepertoireSpec(grid=(("osc.tonic", (1.0,)),), basin_n=3)
    calls = []
    build_repertoire(walker, spec, path, progress=lambda *a: calls.append(a), workers=1)
    n = len(calls)
    build_repertoire(walker, spec, path, progress=lambda *a: calls.append(a), workers=1)
    assert len(calls) == n  # reused
    other = RepertoireSpec(grid=(("osc.tonic", (1.2,)),), basin_n=3)
    with pytest.raises(InputError, match="exists"):
        build_repertoire(walker, other, path, progress=False, workers=1)


@pytest.mark.parametrize("kw, field", [
    ({"grid": (("nope", (1.0,)),)}, "nope"),
    ({"grid": (("osc.tonic", (1.0, 0.5)),)}, "grid 'osc.tonic'"),
    ({"basin_n": 1}, "basin_n"),
    ({"basin_coords": ("dphi_stance", "x9")}, "basin_coords"),
    ({"max_attractors": 0}, "max_attractors"),
    ({"basin_box": ((1.0, 0.0), (0.0, 1.0))}, "basin_box"),
    ({"grid": (("leg_mass_left", (1.0, 2.0)),)}, "legs differ"),
])
def test_bad_spec_names_the_field(walker, kw, field):
    base = {"grid": (("osc.tonic", (1.0,)),)}
    with pytest.raises(InputError, match=field):
        build_repertoire(walker, RepertoireSpec(**{**base, **kw}), progress=False)


def test_direct_labels_when_every_sample_falls_at_once(walker):
    """Regression: a set under which every sample falls in the first step labels them all
    -1 (the benchmark's 64-set grid hit it: an empty batch after the first step)."""
    from qcmotion.bodies.body import body_of
    from qcmotion.core.simulate import batch_step_map

    pd = walker.param_dict()
    p = walker.param_vector()
    g = gait_from(walker, pd, np.array(body_of(walker).section_point))
    Z = np.repeat(g.z[None, :], 4, axis=0)
    Z[:, 1] += np.array([1.5, 2.0, 2.5, 3.0])  # pitching backwards
    Y0 = np.array([walker.section.lift(z, p) for z in Z])
    _, _, S, _ = batch_step_map(walker, Y0, p[None, :], n=1)
    assert np.all(S != 0)
    labels = label_direct(walker, p, Z, g.z[None, :], np.ones(Z.shape[1]), 0.05, 40,
                          Solver())
    assert labels.tolist() == [-1, -1, -1, -1]


def test_dask_worker_processes_build_the_same_repertoire(walker, tmp_path):
    """Real Dask worker processes (the model pickled, its kernels compiled in the workers)
    build the same repertoire as one local process, bit for bit."""
    import os

    import distributed

    spec = RepertoireSpec(grid=(("osc.tonic", (0.8, 1.0)),), basin_n=4)
    local = build_repertoire(walker, spec, tmp_path / "l.zarr", progress=False, workers=1)
    with distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = build_repertoire(walker, spec, tmp_path / "d.zarr", progress=False,
                                  client=client)
        pids = set(client.run(os.getpid).values())
    assert os.getpid() not in pids and len(pids) == 2
    assert local.n_sets == remote.n_sets == 2
    for name in local.ds.data_vars:
        a, b = local.ds[name].values, remote.ds[name].values
        assert a.shape == b.shape, name
        if a.dtype.kind in "fc":
            assert np.array_equal(a, b, equal_nan=True), name
        else:
            assert np.array_equal(a, b), name


def test_label_reuses_neighbours_only_for_the_same_state(rep):
    """Asking every set about one state reuses one neighbour query; a different state is
    looked up afresh: each answer equals a brute-force k-nearest majority vote."""
    from qcmotion.control.repertoire import K_NEIGHBOURS

    samples = np.asarray(rep.ds["samples"].values, dtype=np.float64)
    scale = np.asarray(rep.ds["scale"].values, dtype=np.float64)
    labels = np.asarray(rep.ds["labels"].values).astype(np.int64)
    rng = np.random.default_rng(5)
    states = samples[rng.choice(len(samples), 6, replace=False)]
    states = states + rng.normal(0.0, 0.02, states.shape) * scale

    def brute(i, z):
        d = np.linalg.norm((samples - z) / scale, axis=1)
        votes = labels[i, np.argsort(d, kind="stable")[:K_NEIGHBOURS]]
        counts = np.bincount(votes + 1)
        best = np.flatnonzero(counts == counts.max()) - 1
        return int(votes[0]) if votes[0] in best else int(best[0])

    for z in (*states, states[0]):  # the last one repeats the first after others
        for i in reversed(range(rep.n_sets)):
            assert rep.label(i, z) == brute(i, z)
