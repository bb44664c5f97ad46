"""The shared ring buffer and decision clock of the streaming detectors."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from handover_gym.detectors.ring import DecisionRing, decision_hop


def _feed_in_chunks(ring: DecisionRing, sig: np.ndarray, sizes: list[int]) -> list:
    """(stream index of the window's last sample, window copy) of every decision."""
    out, start = [], 0
    for k in sizes:
        out += [(start + end, w.copy()) for end, w in ring.feed(sig[:, start : start + k])]
        start += k
    assert start == sig.shape[1]
    return out


def _chunks(total: int, rng: np.random.Generator, largest: int) -> list[int]:
    sizes = []
    while sum(sizes) < total:
        sizes.append(int(min(rng.integers(1, largest + 1), total - sum(sizes))))
    return sizes


@pytest.mark.parametrize("largest", [1, 7, 20, 64, 300])
def test_windows_are_the_last_samples_at_every_multiple_of_the_hop(largest: int) -> None:
    rng = np.random.default_rng(largest)
    n, hop, total = 64, 5, 400  # the ring wraps round six times
    sig = rng.normal(size=(2, total))
    got = _feed_in_chunks(DecisionRing(2, n, hop), sig, _chunks(total, rng, largest))
    ends = [end for end, _ in got]
    assert ends == list(range(-(-n // hop) * hop - 1, total, hop))  # from the first full window
    for end, window in got:
        np.testing.assert_array_equal(window, sig[:, end - n + 1 : end + 1])


def test_decision_times_follow_the_rate() -> None:
    hop = decision_hop(1000.0, 50.0)
    ring = DecisionRing(1, 1024, hop)
    ends = [end for end, _ in _feed_in_chunks(ring, np.zeros((1, 2000)), [20] * 100)]
    assert hop == 20 and ends[0] == 1039 and np.all(np.diff(ends) == 20) and ends[-1] == 1999
    assert ring.count == 2000


def test_pad_starts_full_of_the_first_sample() -> None:
    ring = DecisionRing(1, 8, 4, warmup="pad")
    got = _feed_in_chunks(ring, np.arange(1.0, 7.0)[None, :], [3, 3])
    assert [end for end, _ in got] == [3]
    np.testing.assert_array_equal(got[0][1], [[1, 1, 1, 1, 1, 2, 3, 4]])


def test_reset_and_copy() -> None:
    ring = DecisionRing(2, 16, 4)
    sig = np.arange(80.0).reshape(2, 40)
    list(ring.feed(sig))
    twin = ring.copy()
    assert twin.count == ring.count == 40
    np.testing.assert_array_equal(twin.window(), ring.window())
    list(twin.feed(sig[:, :8]))  # the copy moves on alone
    np.testing.assert_array_equal(ring.window(), sig[:, 24:])
    assert copy.deepcopy(ring).count == 40
    ring.reset()
    assert ring.count == 0 and not ring.window().any()
    assert [end for end, _ in ring.feed(sig[:, :20])] == [15, 19]  # the clock starts again


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="rate_hz=300"):
        decision_hop(1000.0, 300.0)
    with pytest.raises(ValueError, match="rate_hz=0"):
        decision_hop(1000.0, 0)
    with pytest.raises(ValueError, match="warmup"):
        DecisionRing(1, 8, 2, warmup="fill")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="hop"):
        DecisionRing(1, 8, 0)
