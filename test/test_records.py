"""uhlm_ros.records: every record decodes to exactly what was encoded (pure, no rclpy)."""
import math

import pytest

from uhlm_ros.records import (Award, Decision, decode_status, EPISODE_STATUS, EpisodeEvent,
                              Learned, TERMINAL)


def _dict(pairs):
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in pairs)
    return dict(pairs)


def test_decision_round_trip_keeps_every_float_bit_for_bit():
    d = Decision(1_500_000_000, 'model', 2, 0.1 + 0.2, -math.pi / 3, 1 / 3, 2.0, -0.7, 4,
                 0.987654321, (0.1, 0.25, 1e-17))
    back = decode_status(Decision.STATUS, '', d.key, _dict(d.values()))
    assert back == d
    assert back.as_terminal().mode == TERMINAL and back.as_terminal().action == -1


def test_learned_round_trip():
    rec = Learned(7, -1, 1.25, 3.5, 'punish', True, 3, -1, 'True', 0.93, 4)
    assert decode_status(Learned.STATUS, '', 7, _dict(rec.values())) == rec


def test_episode_event_round_trip_and_defaults():
    e = EpisodeEvent(9, 'goal', 2, 41, 20.5, 1, 12.25, 4.9, 5.1, 0.3, 'tiny', 3)
    assert decode_status(EPISODE_STATUS, 'goal', 9, _dict(e.values())) == e
    assert e.ends_episode and not EpisodeEvent(1, 'start', 0).ends_episode
    partial = EpisodeEvent.from_values(5, 'timeout', {'episode': 'x'})
    assert partial.event == 'timeout' and partial.episode == -1 and math.isnan(partial.x)


def test_award_vector_and_refusal():
    a = Award(11, -1, -0.25, True)
    assert Award.from_vector(11, *a.vector()) == a
    # A finite total of the critic's components is an award; integral ones stay ints.
    shaped = Award.from_vector(3, -1.05, 0.1, 0.0)
    assert shaped.value == -1.05 and not shaped.visible
    assert type(Award.from_vector(3, 1.0, 0.0, 1.0).value) is int
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match='must be finite'):
            Award.from_vector(1, bad, 0.0, 0.0)


def test_unknown_status_is_none():
    assert decode_status('other', '', 1, {}) is None
