"""training.py: chapter 1.1's loop as `fit`, on a small regression it must learn."""

import numpy as np
import pytest

# torch is imported inside each test: collecting the suite must not pay for it


def problem(rows=256, seed=0):
    """A linear map with a mask, as chapter 1.2's (inputs, targets, valid) tensors."""
    import torch

    g = torch.Generator().manual_seed(seed)
    x = torch.randn(rows, 3, generator=g)
    y = x @ torch.tensor([[1.0], [-2.0], [0.5]])
    valid = torch.ones(rows)
    valid[::4] = 0  # every fourth target is padding: the loss must ignore it
    y[::4] = 1e3  # ... and it is wrong, so a loss that counted it would show
    return x, y, valid


def masked_mse(predicted, target, valid):
    return ((predicted - target).square()[:, 0] * valid).sum() / valid.sum()


def model(seed=0):
    import torch

    torch.manual_seed(seed)
    return torch.nn.Linear(3, 1)


def test_fit_learns_ignores_the_masked_rows_and_reports_each_epoch(capsys):
    from curriculum.common.training import fit

    x, y, valid = problem()
    policy = model()
    fitted = fit(
        policy,
        masked_mse,
        (x, y, valid),
        (x[:64], y[:64], valid[:64]),
        epochs=60,
        batch_size=32,
        lr=0.05,
        rng=np.random.default_rng(0),
    )
    assert len(fitted["loss_curve"]["train"]) == len(fitted["loss_curve"]["val"]) == 60
    assert fitted["loss_curve"]["train"][-1] < 1e-3 < fitted["loss_curve"]["train"][0]
    assert fitted["val_loss"] < 1e-3 and fitted["steps"] == 60 * 8
    weights = policy.weight.detach().numpy()[0]
    assert weights == pytest.approx([1.0, -2.0, 0.5], abs=0.02)  # not pulled to 1e3
    out = capsys.readouterr().out
    assert "epoch    0" in out and "epoch   59" in out and "train: 480 steps" in out


def test_one_seed_gives_the_same_curve_and_another_seed_another():
    from curriculum.common.training import fit

    def curve(seed):
        data = problem()
        return fit(
            model(),
            masked_mse,
            data,
            data,
            epochs=3,
            batch_size=16,
            lr=0.01,
            rng=np.random.default_rng(seed),
        )["loss_curve"]["train"]

    assert curve(0) == curve(0)
    assert curve(0) != curve(1)  # the batch order comes from the rng


def test_a_loss_that_stops_being_finite_exits_with_one_line_naming_epoch_and_step():
    from curriculum.common.training import fit

    x, y, valid = problem()
    with pytest.raises(SystemExit) as caught:
        fit(
            model(),
            masked_mse,
            (x, y * np.inf, valid),
            (x, y, valid),
            epochs=2,
            batch_size=64,
            lr=0.01,
            rng=np.random.default_rng(0),
        )
    message = str(caught.value)
    assert message.startswith("error: the loss became ") and "\n" not in message
    assert "at epoch 0, step 0" in message and "nothing saved" in message
