"""torch and tacl in one process, imported in either order: one libtorch
serves both, and a curriculum update (the CVAE's refit, libtorch's autograd)
runs beside torch's own work."""

import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import {first}
    import {second}
    import numpy as np
    x = torch.randn(64, 8, requires_grad=True)
    (x ** 2).sum().backward()           # torch's autograd before
    t = tacl.Terrain({{"map": {{"preset": "map-a", "map_a": {{"length_m": 16.0, "width_m": 10.0,
        "obstacles": 14, "bands": 7, "margin_m": 1.2}}}},
        "curriculum": {{"update_every_iterations": 4, "min_update_gap_iterations": 1,
        "queue_size": 256, "min_labels_per_class": 16}}}})
    cap = tacl.CapabilityModel(capability_m=0.2)
    f = tacl.known_answer_loop(t, cap, 32, 8, seed=3, heldout_trajectories=50)
    assert f["updates"] >= 1, f
    y = torch.nn.Linear(8, 1)(x).sum()
    y.backward()                        # and after
    assert torch.isfinite(x.grad).all()
    print("ok", tacl.libtorch_version(), torch.__version__)
    """
)


@pytest.mark.parametrize("first,second", [("torch", "tacl"), ("tacl", "torch")])
def test_torch_and_tacl_in_one_process(first, second):
    r = subprocess.run(
        [sys.executable, "-c", SCRIPT.format(first=first, second=second)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.startswith("ok")


def test_the_module_names_the_torch_it_was_built_for():
    import torch

    import tacl

    assert tacl.libtorch_version().split("+")[0] == torch.__version__.split("+")[0]
