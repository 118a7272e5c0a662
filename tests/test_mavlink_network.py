"""The network: routing along the graph, cuts, seeded loss, latency and jitter, counters."""

from __future__ import annotations

import math

import pytest

from xrae_jsbsim.mavlink import Network, NetworkError
from xrae_jsbsim.mavlink.network import LinkKind, agent, gcs, vehicle

EDGES = [(1, 2), (1, 3), (2, 4), (3, 4)]


def test_neighbour_frames_follow_the_graph():
    net = Network(4, EDGES, with_gcs=True)
    net.send(agent(1), LinkKind.NEIGHBOUR, b"x1", 0.0)
    net.send(vehicle(2), LinkKind.ONBOARD, b"odo", 0.0)
    net.send(gcs(), LinkKind.GCS, b"cmd", 0.0)
    got = sorted((str(d), str(s), f) for d, s, f in net.due(0.0))
    assert got == sorted([
        ("agent2", "agent1", b"x1"), ("agent3", "agent1", b"x1"), ("agent2", "vehicle2", b"odo"),
        *[(f"vehicle{i}", "gcs", b"cmd") for i in (1, 2, 3, 4)],
    ])
    assert net.in_flight == 0


def test_cut_one_direction_and_restore():
    net = Network(4, EDGES)
    net.cut(1, 2, at_s=1.0, restore_s=2.0, both=False)
    for k in range(300):  # 100 Hz for 3 s
        t = k / 100
        net.send(agent(1), LinkKind.NEIGHBOUR, b"a", t)
        net.send(agent(2), LinkKind.NEIGHBOUR, b"b", t)
        net.due(t)
    s12 = net.link(agent(1), agent(2)).stats
    s21 = net.link(agent(2), agent(1)).stats
    assert (s12.sent, s12.delivered, s12.dropped_cut) == (300, 200, 100)  # [1, 2) s cut
    assert (s21.sent, s21.delivered, s21.dropped) == (300, 300, 0)


def test_seeded_loss_is_reproducible_and_near_its_rate():
    def run(seed):
        net = Network(4, EDGES, seed=seed)
        net.impair(1, 2, loss_probability=0.2)
        for k in range(5000):
            net.send(agent(1), LinkKind.NEIGHBOUR, b"a", k * 0.01)
            net.due(k * 0.01)
        return net.link(agent(1), agent(2)).stats

    a, b, c = run(1), run(1), run(2)
    assert a.as_dict() == b.as_dict()  # same seed, same drops
    assert a.dropped_loss != c.dropped_loss
    # Binomial(5000, 0.2): sd = 28 frames; 5 sd = 141.
    assert abs(a.dropped_loss - 1000) < 141
    assert a.delivered + a.dropped == 5000


def test_impairment_stays_on_its_link():
    net = Network(4, EDGES, seed=0)
    net.impair(1, 2, loss_probability=1.0)
    net.send(agent(1), LinkKind.NEIGHBOUR, b"a", 0.0)
    assert [str(d) for d, _, _ in net.due(0.0)] == ["agent3"]


def test_latency_and_jitter_delay_delivery():
    net = Network(4, EDGES, seed=3)
    net.impair(1, 3, latency_s=0.05, jitter_s=0.02)
    net.send(agent(1), LinkKind.NEIGHBOUR, b"a", 1.0)
    assert [str(d) for d, _, _ in net.due(1.0)] == ["agent2"]  # ideal link: at once
    assert net.due(1.049) == []  # not before the fixed latency
    assert [str(d) for d, _, _ in net.due(1.0701)] == ["agent3"]  # within latency + jitter
    st = net.link(agent(1), agent(3)).stats
    assert (st.sent, st.delivered) == (1, 1)


def test_bad_configuration_is_a_typed_error():
    net = Network(4, EDGES)
    with pytest.raises(NetworkError, match="no link agent1 -> agent4"):
        net.cut(1, 4, at_s=1.0)
    with pytest.raises(NetworkError, match="after cut time"):
        net.cut(1, 2, at_s=2.0, restore_s=1.0)
    with pytest.raises(NetworkError, match=r"\[0, 1\]"):
        net.impair(1, 2, loss_probability=1.5)
    with pytest.raises(NetworkError, match=r"agents are 1\.\.4"):
        Network(4, [(1, 5)])
    assert net.link(agent(1), agent(2)).is_up(math.inf)
