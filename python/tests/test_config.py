"""Configurations from Python: the TOML tables' fields, defaults, ranges and
messages."""

import pytest

import tacl


def test_unknown_field_is_named():
    with pytest.raises(ValueError, match="unknown field `num_env`"):
        tacl.Terrain({"runner": {"num_env": 4}})


def test_out_of_range_field_is_named_with_its_range():
    with pytest.raises(ValueError, match="runner.num_envs"):
        tacl.Env({"runner": {"num_envs": 0}})


def test_toml_text_and_a_file_read_the_same(tmp_path):
    text = 'seed = 5\n[map]\npreset = "flat"\nflat_size_m = [8.0, 8.0]\n'
    p = tmp_path / "run.toml"
    p.write_text(text)
    a = tacl.Terrain(text)
    b = tacl.Terrain(p)
    c = tacl.Terrain({"seed": 5, "map": {"preset": "flat", "flat_size_m": [8.0, 8.0]}})
    assert a.map == b.map == c.map
    assert a.map.extent_m == pytest.approx((8.0, 8.0), abs=0.06)


def test_a_bad_file_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[map]\npreset = 3\n")
    with pytest.raises(ValueError, match="bad.toml"):
        tacl.Terrain(p)
    with pytest.raises(TypeError, match="config"):
        tacl.Terrain(42)


def test_default_config_lists_every_table():
    text = tacl.default_config()
    for table in ["[runner]", "[map]", "[tasks]", "[curriculum]", "[env", "[ppo]"]:
        assert table in text
