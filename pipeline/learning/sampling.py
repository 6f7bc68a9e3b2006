"""Class balancing by oversampling and Monte-Carlo validation splits (§7.2-§7.4), as row
weights: a row drawn k times weighs k, which trains an SVM exactly as k copies would.

Two recipes (Q26): `leaky` balances first and splits the balanced set, so copies of one
minority row can land on both sides (the reference); `clean` splits the unique rows first and
balances the training part only (the corrected mode).
"""

from __future__ import annotations

import numpy as np


def oversample_counts(labels: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Copies of each row so that every class has as many rows as the largest ('INC').

    A class of S rows grown to L rows: floor(L / S) copies of every row, plus one more copy of
    a random (L mod S)-subset, drawn without replacement.
    """
    labels = np.asarray(labels)
    counts = np.zeros(len(labels), dtype=np.int64)
    classes, sizes = np.unique(labels, return_counts=True)
    largest = sizes.max()
    for c, size in zip(classes, sizes, strict=True):
        rows = np.flatnonzero(labels == c)
        counts[rows] = largest // size
        extra = rng.choice(rows, largest % size, replace=False)
        counts[extra] += 1
    return counts


def mc_split(
    labels: np.ndarray,
    counts: np.ndarray,
    rng: np.random.Generator,
    train_ratio: float = 0.8,
    stratified: bool = True,
):
    """One Monte-Carlo split of a weighted (balanced) set: (train weights, validation weights).

    The balanced set is the rows repeated `counts` times; round(train_ratio * n) of its
    entries (per class when `stratified`) go to training, the rest to validation.
    """
    entries = np.repeat(np.arange(len(labels)), counts)
    groups = (
        [np.flatnonzero(labels[entries] == c) for c in np.unique(labels)]
        if stratified
        else [np.arange(len(entries))]
    )
    train_pos = []
    for g in groups:
        take = int(np.round(train_ratio * len(g)))
        train_pos.append(rng.choice(g, take, replace=False))
    train = np.zeros(len(entries), bool)
    train[np.concatenate(train_pos)] = True
    w_train = np.bincount(entries[train], minlength=len(labels))
    w_val = np.bincount(entries[~train], minlength=len(labels))
    return w_train.astype(float), w_val.astype(float)


def clean_split(
    labels: np.ndarray, rng: np.random.Generator, train_ratio: float = 0.8, stratified: bool = True
):
    """A split of the unique rows, then balancing of the training part only (Q26 fixed)."""
    labels = np.asarray(labels)
    groups = (
        [np.flatnonzero(labels == c) for c in np.unique(labels)]
        if stratified
        else [np.arange(len(labels))]
    )
    train = np.zeros(len(labels), bool)
    for g in groups:
        train[rng.choice(g, int(np.round(train_ratio * len(g))), replace=False)] = True
    w_train = np.zeros(len(labels))
    w_train[train] = oversample_counts(labels[train], rng)
    return w_train, (~train).astype(float)


def subsample(
    weights: np.ndarray, labels: np.ndarray, max_rows: int | None, rng: np.random.Generator
) -> np.ndarray:
    """Cap the weighted training set at `max_rows` entries, the same share per class.

    Entries (row copies) are drawn without replacement from the weighted set, so the class
    balance is kept. None keeps everything.
    """
    total = int(weights.sum())
    if max_rows is None or total <= max_rows:
        return weights
    entries = np.repeat(np.arange(len(weights)), weights.astype(np.int64))
    keep = []
    for c in np.unique(labels[entries]):
        pos = np.flatnonzero(labels[entries] == c)
        keep.append(rng.choice(pos, round(max_rows * len(pos) / total), replace=False))
    return np.bincount(entries[np.concatenate(keep)], minlength=len(weights)).astype(float)
