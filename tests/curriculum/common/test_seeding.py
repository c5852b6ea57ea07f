"""set_seed: one seed drives python, numpy and torch, and hands back a numpy
Generator."""

import random

import numpy as np
import pytest


def draws(seed):
    import torch

    from curriculum.common.seeding import set_seed

    rng = set_seed(seed)
    return (
        random.random(),
        float(np.random.rand()),
        torch.rand(3).tolist(),
        rng.permutation(20).tolist(),
    )


def test_same_seed_gives_the_same_draws_from_every_source():
    assert draws(7) == draws(7)


def test_different_seeds_differ_in_every_source():
    a, b = draws(0), draws(1)
    assert all(x != y for x, y in zip(a, b, strict=True))


def test_returns_a_numpy_generator_independent_of_the_global_state():
    from curriculum.common.seeding import set_seed

    rng = set_seed(3)
    assert isinstance(rng, np.random.Generator)
    expected = np.random.default_rng(3).permutation(10)
    np.random.rand(100)  # disturbing numpy's global state must not shift the Generator
    assert rng.permutation(10).tolist() == expected.tolist()


def test_torch_is_put_in_deterministic_mode():
    import torch

    from curriculum.common.seeding import set_seed

    set_seed(0)
    assert torch.are_deterministic_algorithms_enabled()
    assert torch.backends.cudnn.deterministic and not torch.backends.cudnn.benchmark


def test_seeded_training_is_bit_identical():
    import torch

    from curriculum.common.seeding import set_seed

    def train():
        set_seed(5)
        net = torch.nn.Sequential(
            torch.nn.Linear(10, 32), torch.nn.ReLU(), torch.nn.Linear(32, 2)
        )
        opt = torch.optim.Adam(net.parameters(), lr=1e-2)
        x, y = torch.randn(64, 10), torch.randn(64, 2)
        for _ in range(20):
            loss = torch.nn.functional.mse_loss(net(x), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
        return torch.cat([p.detach().flatten() for p in net.parameters()])

    assert torch.equal(train(), train())


@pytest.mark.parametrize("bad", [-1, 1.5, "0", True])
def test_rejects_a_seed_that_is_not_a_non_negative_int(bad):
    from curriculum.common.seeding import set_seed

    with pytest.raises((TypeError, ValueError), match="seed"):
        set_seed(bad)
