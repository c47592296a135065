"""The running estimates agree with the offline statistics they stand in for, on the same values."""

from __future__ import annotations

import numpy as np
import pytest

from ingest.formats import Tracks, parse_document
from ingest.parser.comotion import calibrate_contact
from ingest.parser.running import RunningContact, RunningNoise, histogram_quantile
from ingest.parser.simulate import simulate
from ingest.parser.state_variables import ParserConfig, adapted, compute, keypoint_noise, scene_from_tracks


@pytest.mark.parametrize("noise_mm", [1.0, 6.0, 12.0])
def test_running_noise_is_the_offline_estimate_within_one_percent(noise_mm: float) -> None:
    tr = parse_document(simulate(4, legs=2, noise_mm=noise_mm)[0])
    assert isinstance(tr, Tracks)
    scene = scene_from_tracks(tr)
    running = RunningNoise()
    for p in scene.hand_points:
        w = p[:, 0, :]
        running.add(np.abs(w[2:] - 2 * w[1:-1] + w[:-2]))  # NaN rows (dropouts) are left out, as offline
    assert running.sigma() == pytest.approx(keypoint_noise(scene.time, scene.hand_points), rel=0.01)


def test_running_contact_is_the_offline_calibration_within_a_bin() -> None:
    """Fed a recording's co-motion frames in chunks, the running calibration gives each hand the
    offline contact distance within 0.5 mm, from the same frames and source."""
    tr = parse_document(simulate(6, legs=4, noise_mm=3.0)[0])
    assert isinstance(tr, Tracks)
    scene = scene_from_tracks(tr)
    config = adapted(ParserConfig(), scene)
    sv = compute(scene, config)
    contact, report = calibrate_contact(sv.hand_object, sv.carried, scene.hand_ids, config.inhand_distance,
                                        config.contact_margin, config.contact_max)
    running = RunningContact(scene.hand_ids, config.inhand_distance, config.contact_margin, config.contact_max)
    for a in range(0, scene.time.size, 97):
        running.add(sv.hand_object[a : a + 97], sv.carried[a : a + 97])
    got, got_report = running.estimate()
    assert any(r["source"] == "own" for r in report.values())
    assert np.abs(got - contact).max() <= 0.0005, (got, contact)
    for h in scene.hand_ids:
        assert (got_report[h]["source"], got_report[h]["frames"]) == (report[h]["source"], report[h]["frames"])


def test_histogram_quantile_is_within_a_bin_of_the_percentile() -> None:
    rng = np.random.default_rng(1)
    values = rng.uniform(0.02, 0.09, 500)
    edges = np.arange(0, 0.1201, 0.0005)
    counts = np.histogram(values, edges)[0]
    for q in (0.1, 0.5, 0.9):
        assert abs(histogram_quantile(counts, edges, q) - np.percentile(values, 100 * q)) <= 0.0005
