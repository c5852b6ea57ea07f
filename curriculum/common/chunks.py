"""Chunk targets from demonstrations: each frame's next K actions, padded at the end.

Chapter 1.2's chunking.py builds them in its own data region, where they are the lesson;
chapter 1.3's diffusion policy fits the same targets, so they live here for it (and for
any later chapter that plans in chunks), computed exactly as chunking.py computes them.
"""

import numpy as np


def chunk_targets(actions, episode_ids, chunk_size: int):
    """(chunks float[frames, K, 2], is_pad bool[frames, K]) for frames stored episode by
    episode.

    The target of frame t is its episode's actions t .. t+K-1. Near an episode's end
    fewer than K remain: the rest repeat its last action (so every target has K rows)
    and is_pad marks them, to be left out of the loss. Nothing comes from the next
    episode. ValueError if the frames are not stored episode by episode.
    """
    episode_ids = np.asarray(episode_ids)
    if np.any(np.diff(episode_ids) < 0):
        raise ValueError("the frames are not stored episode by episode")
    _, first_frames, lengths = np.unique(
        episode_ids, return_index=True, return_counts=True
    )
    last_frame = np.repeat(first_frames + lengths - 1, lengths)
    future = np.arange(len(actions))[:, None] + np.arange(chunk_size)[None, :]
    is_pad = future > last_frame[:, None]
    return np.asarray(actions)[np.minimum(future, last_frame[:, None])], is_pad
