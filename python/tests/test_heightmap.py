"""Height maps from NumPy and files, generators, traversability, E_hard and
the RandST sampler."""

import numpy as np
import pytest

import tacl


def ramp(ny=30, nx=50):
    y, x = np.mgrid[0:ny, 0:nx]
    return (0.005 * (x + 2 * y)).astype(np.float32)


def test_numpy_round_trip_keeps_every_height_and_the_geometry():
    h = ramp()
    m = tacl.HeightMap(h, cell_m=0.1, origin_m=(-2.0, 1.5))
    assert m.shape == (30, 50)
    assert m.heights.dtype == np.float32
    np.testing.assert_array_equal(m.heights, h)
    assert m.cell_m == pytest.approx(0.1)
    assert m.origin_m == pytest.approx((-2.0, 1.5))
    # heights[iy, ix] lies at origin + (ix, iy) * cell.
    assert m.sample(-2.0 + 7 * 0.1, 1.5 + 3 * 0.1) == pytest.approx(h[3, 7], abs=1e-6)


def test_float64_is_converted_and_other_dtypes_are_refused():
    h = ramp().astype(np.float64)
    np.testing.assert_allclose(tacl.HeightMap(h).heights, h, atol=1e-7)
    with pytest.raises(TypeError, match="heights: expected a floating array.*int64"):
        tacl.HeightMap(np.zeros((4, 4), np.int64))


def test_wrong_shape_and_nan_heights_raise_clear_errors():
    with pytest.raises(ValueError, match=r"heights: expected shape \(any, any\), got \[16\]"):
        tacl.HeightMap(np.zeros(16, np.float32))
    h = ramp()
    h[4, 9] = np.nan
    with pytest.raises(ValueError, match=r"height NaN at cell \(ix 9, iy 4\) is not finite"):
        tacl.HeightMap(h)
    with pytest.raises(ValueError, match="cell size"):
        tacl.HeightMap(ramp(), cell_m=0.0)


@pytest.mark.parametrize("name", ["map.npy", "map.png"])
def test_file_round_trip_through_the_sidecar(tmp_path, name):
    m = tacl.HeightMap(ramp(), cell_m=0.05, origin_m=(1.0, 2.0))
    p = tmp_path / name
    m.save(p)
    assert p.with_suffix(".json").is_file() or any(tmp_path.glob("*.json"))
    back = tacl.HeightMap.load(p)
    assert back == m  # heights are multiples of 0.005 m: exact in 16-bit PNG too


def test_a_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.npy"):
        tacl.HeightMap.load(tmp_path / "nothing.npy")


def test_map_a_generator_traversability_and_sampler(small_terrain):
    t = small_terrain
    assert t.map.extent_m == pytest.approx((16.0, 10.0), abs=0.06)
    trav = t.traversable
    assert trav.dtype == np.bool_ and trav.shape == t.map.shape
    assert 0.2 < trav.mean() < 1.0  # obstacle edges and the border are not
    a = t.random_sampler(seed=7).sample_batch(20)
    b = t.random_sampler(seed=7).sample_batch(20)
    np.testing.assert_array_equal(a, b)  # seeded
    for w in a:
        assert t.is_feasible(w) and t.hard_energy(w) == 0.0
    # A waypoint off the map is refused with its field named.
    with pytest.raises(ValueError, match="waypoints"):
        t.hard_energy(np.array([[1.0, 1.0], [100.0, 1.0]], np.float32))


def test_a_terrain_on_a_user_map_and_map_hcl_lanes():
    flat = tacl.Terrain(map=tacl.HeightMap(np.zeros((100, 120), np.float32)))
    assert flat.traversable[10:-10, 10:-10].all()
    assert flat.lanes() == []
    hcl = tacl.Terrain({"map": {"preset": "map-hcl"}})
    lanes = hcl.lanes()
    assert {l["family"] for l in lanes} >= {"gap", "hurdle"} or len(lanes) > 0


def test_descriptors_shapes_and_values(small_terrain):
    w = small_terrain.random_sampler(seed=3).sample()
    d = tacl.describe(small_terrain, w)
    n = len(w) - 1
    assert d["h_c"].shape[0] == n and d["h_c"].shape == d["m_c"].shape
    assert d["yaw"].shape == (n,)
    assert np.isfinite(d["h_c"]).all()
    # The first segment has no previous one: its previous patch is masked out.
    assert d["m_p"][0].sum() == 0 and d["m_p"][1].sum() > 0
