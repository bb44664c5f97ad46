"""Tests of the iCub grasp recording parser (real data bundled in envs/data/real/icub-grasp)."""

from __future__ import annotations

import doctest
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from handover_gym.detectors.haptic import icub
from handover_gym.detectors.haptic.icub import (
    grasps_to_series,
    load_grasp_file,
    load_icub_dataset,
    parse_grasps,
)
from handover_gym.envs.realdata import data_dir

#: The bundled recordings (they ship with the package: no skip when missing, a failure).
ROOT = data_dir("icub-grasp") / "iCubGraspDataset"

ENC = " ".join(["20.5"] * 9)
TMAX = " ".join(["14.0"] * 5)
CELLS = "\n".join([" ".join(["242.0"] * 12)] * 5)
SLICE = f"{ENC}\n{TMAX}\n{CELLS}\n"


def test_doctests() -> None:
    result = doctest.testmod(icub)
    assert result.attempted >= 2 and result.failed == 0


def test_real_dataset_counts() -> None:
    data = load_icub_dataset(ROOT)
    counts = Counter(data.labels)
    assert "full_coke" not in counts
    assert len(counts) == 10  # 11 classes minus full_coke
    assert sum(counts.values()) == 203
    assert counts["none"] == 22 and counts["empty_coke"] == 21 and counts["book"] == 20
    lengths = [len(g.encoders) for g in data.grasps]
    assert min(lengths) == 4 and max(lengths) == 22  # the 24-slice grasp is a full_coke one


def test_real_first_slice_values() -> None:
    (grasp,) = load_grasp_file(ROOT / "blue_bear_1.txt")
    np.testing.assert_allclose(grasp.encoders[0, :3], [20.7273, 81.0666, 15.3808])
    np.testing.assert_allclose(grasp.tactile_max[0], [14.0, 15.0, 11.0, 14.0, 11.0])
    assert grasp.tactile[0, 2, 3] == 251.0
    assert grasp.tactile.shape[1:] == (5, 12)


def test_include_full_coke_on_request() -> None:
    data = load_icub_dataset(ROOT, exclude=())
    assert Counter(data.labels)["full_coke"] == 27


def test_series_layout() -> None:
    grasps = parse_grasps("-10000\n" + SLICE * 3) + parse_grasps("-10000\n" + SLICE * 5)
    x, n_channels = grasps_to_series(grasps)
    assert n_channels == 14
    assert x.shape == (2, 14 * 5)
    assert np.isnan(x[0, 3:5]).all() and np.isfinite(x[1]).all()
    assert x[0, 0] == 20.5 and x[0, 9 * 5] == 14.0


def test_crlf_and_several_grasps() -> None:
    text = ("-10000\r\n" + SLICE.replace("\n", " \r\n") * 2) * 2
    grasps = parse_grasps(text, source="two.txt")
    assert len(grasps) == 2 and all(len(g.encoders) == 2 for g in grasps)


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("-10000\n" + SLICE + "1 2 3\n", 9, "expected 9 values"),
        ("-10000\n" + ENC + "\n" + TMAX + " 7\n", 3, "expected 5 values"),
        ("-10000\n" + SLICE + ENC + "\n", 9, "cut short"),
        ("-10000\n" + ENC.replace("20.5", "x", 1) + "\n", 2, "not a list of numbers"),
        (SLICE, 1, "before the first -10000"),
        ("-10000\n-10000\n" + SLICE, 1, "without any time slice"),
        ("", 1, "no grasp"),
    ],
)
def test_malformed_names_file_and_line(text: str, line: int, what: str, tmp_path: Path) -> None:
    path = tmp_path / "bad_1.txt"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"bad_1\.txt: line {line}: .*{what}"):
        load_grasp_file(path)


def test_bad_root_and_channels(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="root"):
        load_icub_dataset(tmp_path / "missing")
    with pytest.raises(ValueError, match="root"):
        load_icub_dataset(tmp_path)
    with pytest.raises(ValueError, match="channels"):
        grasps_to_series(parse_grasps("-10000\n" + SLICE), channels=("pressure",))
