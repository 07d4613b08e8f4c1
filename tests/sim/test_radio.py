"""The radio model of the simulated ground station: seeded, its loss in bursts at the configured
long-run fraction, jitter within bounds, duplicates, reordering and blackouts."""

from __future__ import annotations

import numpy as np
import pytest

from sim.radio import RADIO_PRESETS, RadioChannel, RadioModel, radio_preset


def run(model: RadioModel, n: int, seed: int = 0) -> tuple[RadioChannel, list[list[float]]]:
    channel = RadioChannel(model, seed)
    return channel, [channel.deliveries(i * model.period_s) for i in range(n)]


def test_the_same_seed_gives_the_same_deliveries_and_another_seed_others():
    model = radio_preset("sik")
    assert run(model, 500, 4)[1] == run(model, 500, 4)[1]
    assert run(model, 500, 4)[1] != run(model, 500, 5)[1]


def test_sik_loses_its_fraction_in_bursts_and_delays_within_latency_plus_jitter():
    model = radio_preset("sik")
    channel, out = run(model, 40_000, 1)
    lost = np.array([not d for d in out])
    assert lost.mean() == pytest.approx(model.loss, abs=0.01)
    runs, current = [], 0
    for x in lost:
        if x:
            current += 1
        elif current:
            runs.append(current)
            current = 0
    assert np.mean(runs) == pytest.approx(model.burst_len, rel=0.15)
    delays = [d[0] - i * model.period_s for i, d in enumerate(out) if d]
    extra = model.period_s  # a reordered message is held one more period
    assert min(delays) >= model.latency_s
    assert max(delays) <= model.latency_s + model.jitter_s + extra + 1e-9
    assert channel.duplicated > 0 and channel.reordered > 0
    assert sum(len(d) for d in out) == len(out) - channel.lost + channel.duplicated


def test_a_blackout_loses_everything_sent_inside_it_and_nothing_else():
    model = radio_preset("ideal")
    channel = RadioChannel(model, 0)
    channel.blackout(1.0, 2.0)
    sent = {t: channel.deliveries(t) for t in np.arange(0.0, 3.0, 0.04)}
    assert all(not d for t, d in sent.items() if 1.0 <= t < 2.0)
    assert all(d == [t] for t, d in sent.items() if not 1.0 <= t < 2.0)


def test_presets_and_bad_values_name_the_field():
    assert set(RADIO_PRESETS) == {"sik", "wifi", "ideal"}
    assert radio_preset("wifi", rate_hz=50.0).period_s == pytest.approx(0.02)
    with pytest.raises(ValueError, match="radio 'lora'"):
        radio_preset("lora")
    with pytest.raises(ValueError, match="loss"):
        RadioModel("x", 25.0, 0.0, 0.0, 1.5)
