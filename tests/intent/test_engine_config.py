"""EngineConfig: documented defaults, one validation table, errors naming key and range."""

import dataclasses

import pytest

from intent.config import ENGINE_SPECS, EngineConfig


def test_defaults_are_the_prototypes_working_configuration():
    cfg = EngineConfig()
    assert (cfg.selector, cfg.bases, cfg.prior, cfg.adapt) == (
        "posterior",
        "signed",
        "gaussian",
        "yaw",
    )
    assert (cfg.n_primitives, cfg.queue_length, cfg.window, cfg.label_delay) == (101, 10, 10, 5)
    assert (cfg.sigma_sel, cfg.sigma_u, cfg.beta, cfg.prior_std, cfg.eps) == (
        0.05,
        0.05,
        8.0,
        0.02,
        0.05,
    )
    assert cfg.train_samples == 12 and cfg.available_count == 101 and cfg.adapted_dims == (1,)
    assert set(cfg.to_mapping()) == set(ENGINE_SPECS)


def test_literal_reading_and_prior_only_are_selectable():
    literal = dataclasses.replace(
        EngineConfig(), selector="nearest", label_delay=1, bases="squared"
    )
    assert literal.selector == "nearest" and literal.label_delay == 1
    assert dataclasses.replace(EngineConfig(), beta=0).beta == 0.0
    assert EngineConfig(adapt="all").adapted_dims == (0, 1, 2)


def test_from_mapping_round_trips_and_normalises_types():
    cfg = EngineConfig.from_mapping({"n_primitives": 501.0, "beta": 4, "selector": "nearest"})
    assert cfg.n_primitives == 501 and isinstance(cfg.beta, float)
    assert EngineConfig.from_mapping(cfg.to_mapping()) == cfg


@pytest.mark.parametrize(
    "key,value",
    [
        ("beta", -1.0),
        ("n_primitives", 2),
        ("sigma_sel", 0.0),
        ("selector", "quantile"),
        ("eps", 1.5),
        ("window", 0),
        ("prior_std", float("nan")),
        ("candidate_input", 1),
    ],
)
def test_bad_values_name_the_key_and_the_allowed_values(key, value):
    with pytest.raises(ValueError, match=f"engine.{key}: value .* is not allowed; expected"):
        EngineConfig.from_mapping({key: value})
    with pytest.raises(ValueError, match=f"engine.{key}"):
        dataclasses.replace(EngineConfig(), **{key: value})


def test_even_library_sizes_are_rejected_because_zero_must_be_a_member():
    with pytest.raises(ValueError, match="engine.n_primitives: value 100 .*odd"):
        EngineConfig(n_primitives=100)
    with pytest.raises(ValueError, match="engine.speed_levels"):
        EngineConfig(speed_levels=4)


def test_unknown_keys_are_errors():
    with pytest.raises(ValueError, match="engine.quantile: unknown key"):
        EngineConfig.from_mapping({"quantile": True})
