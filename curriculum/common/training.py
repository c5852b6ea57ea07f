"""Chapter 1.1's training loop as one call, for any program that reuses it.

bc.py spells the loop out line by line, because there it is the lesson. Chapter 1.2's
chunking.py changes what is fitted and how it is scored, not how it is fitted, so it
calls `fit` with its own loss and shows that instead. It is bc.py's loop with the cosine
schedule (bc.py's default; its --lr_schedule constant is not offered here) and one
rerun point per epoch for the train loss, where bc.py logs every step.
"""

import math
import sys
import time

import numpy as np
import torch


def fit(policy, loss_fn, train, val, *, epochs, batch_size, lr, rng, rr=None):
    """Fit ``policy`` by minibatch Adam, the learning rate decayed to 0 on a cosine.

    ``train`` and ``val`` are tuples of tensors on the policy's device, inputs first. A
    batch is the same rows of each, scored ``loss_fn(policy(inputs), *the_rest)``; the
    rows are shuffled every epoch by a torch Generator seeded from one draw of ``rng``,
    the run's Generator, so one --seed fixes them too. A loss that stops being finite
    ends the run with one line naming its epoch and step, before anything is saved.
    With ``rr`` (the rerun module, recording) each epoch's mean train loss and val loss
    are logged.

    Returns {"loss_curve": {"train": [...], "val": [...]} (per epoch, 6 significant
    digits), "train_loss", "val_loss" (the last epoch's), "steps", "seconds"}.
    """
    inputs, device = train[0], train[0].device
    # fused: one kernel for the whole Adam update (bc.py's train region says why)
    optimizer = torch.optim.Adam(policy.parameters(), lr, fused=device.type != "mps")
    total_steps = epochs * math.ceil(len(inputs) / batch_size)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=total_steps)
    batch_order = torch.Generator().manual_seed(int(rng.integers(2**62)))
    step, started, loss_curve = 0, time.perf_counter(), {"train": [], "val": []}
    for epoch in range(epochs):
        policy.train()
        step_losses = []
        for batch in torch.randperm(len(inputs), generator=batch_order).split(
            batch_size
        ):
            loss = loss_fn(policy(inputs[batch]), *(part[batch] for part in train[1:]))
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            scheduler.step()
            step_losses.append(loss.detach())
        # one device sync per epoch
        step_losses = torch.stack(step_losses).cpu().numpy()
        if not np.isfinite(step_losses).all():  # diverged: every later number is noise
            bad = int(np.argmin(np.isfinite(step_losses)))
            sys.exit(
                f"error: the loss became {step_losses[bad]} at epoch {epoch}, step "
                f"{step + bad} (try a smaller --lr); nothing saved"
            )
        policy.eval()
        with torch.no_grad():
            val_loss = loss_fn(policy(val[0]), *val[1:]).item()
        train_loss = float(step_losses.mean())
        loss_curve["train"].append(float(f"{train_loss:.6g}"))
        loss_curve["val"].append(float(f"{val_loss:.6g}"))
        if rr is not None:
            rr.set_time("step", sequence=step + len(step_losses))
            rr.log("policy/loss/train", rr.Scalars([train_loss]))
            rr.log("policy/loss/val", rr.Scalars([val_loss]))
        step += len(step_losses)
        if epoch % 50 == 0 or epoch == epochs - 1:
            print(
                f"epoch {epoch:4d}  train_loss {train_loss:.5f}  val_loss {val_loss:.5f}"
            )
    seconds = time.perf_counter() - started
    print(
        f"train: {step} steps in {seconds:.1f} s "
        f"({1e3 * seconds / step:.2f} ms/step, {torch.get_num_threads()} threads)"
    )
    return {
        "loss_curve": loss_curve,
        "train_loss": train_loss,
        "val_loss": val_loss,
        "steps": step,
        "seconds": seconds,
    }
