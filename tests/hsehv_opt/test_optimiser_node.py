"""The optimiser node as an installed executable, driven over DDS (loopback, private domain)."""

from __future__ import annotations

import math
import time

import pytest

pytestmark = pytest.mark.ros

FAST = dict(generations=30, population=20)


@pytest.fixture
def optimiser(start_node, rclpy_node):
    """The node process and clients for its three services plus the progress topic."""
    from hsehv_msgs.msg import OptimiseProgress
    from hsehv_msgs.srv import Evaluate, Optimise
    from std_srvs.srv import Trigger

    proc = start_node("hsehv_opt", "optimiser", "--ros-args", "-p", "max_pareto:=50")
    node = rclpy_node
    clients = {
        "optimise": node.create_client(Optimise, "/optimiser/optimise"),
        "evaluate": node.create_client(Evaluate, "/optimiser/evaluate"),
        "cancel": node.create_client(Trigger, "/optimiser/cancel"),
    }
    progress: list = []
    node.create_subscription(OptimiseProgress, "/optimiser/progress", progress.append, 1000)
    ok = node.spin_until(lambda: all(c.service_is_ready() for c in clients.values()), 20.0)
    assert ok, f"services did not appear; node output:\n{proc.output()}"
    node.progress = progress
    node.proc = proc
    return node, clients


def call(node, client, request, timeout=30.0):
    fut = client.call_async(request)
    assert node.spin_until(fut.done, timeout), "no answer in time"
    return fut.result()


def optimise_request(**fields):
    from hsehv_msgs.srv import Optimise

    req = Optimise.Request()
    req.seed = -1
    for k, v in fields.items():
        setattr(req, k, v)
    return req


def test_optimise_evaluate_during_run_concurrent_refused_and_cancel(optimiser):
    from hsehv_msgs.srv import Evaluate
    from std_srvs.srv import Trigger

    node, cl = optimiser
    # 1. A short run completes and fills the response.
    res = call(node, cl["optimise"], optimise_request(**FAST))
    assert res.success, res.message
    assert 2e5 <= res.chosen.k <= 5e5 and 6.4 <= res.chosen.shoe_distance <= 6.7
    assert res.chosen.d2 == pytest.approx(-math.sqrt(4 * res.chosen.k / 1535.0) / (2 * math.pi))
    assert abs(res.chosen_d1_verified - res.chosen.d1) < 0.05
    assert res.r2_test > 0.9 and 5 < len(res.pareto) <= 50 and len(res.coefficients) == 10
    ks = [d.k for d in res.pareto]
    assert min(ks) <= res.chosen.k <= max(ks)
    assert res.coefficient_names[0] == "k^2" and len(res.reference_point) == 2
    assert res.evaluations == 30 * 20 and res.true_evaluations >= 40 and res.hypervolume > 0
    assert node.spin_until(lambda: any(p.phase == "done" for p in node.progress), 5.0)
    gens = [p.generation for p in node.progress if p.phase == "searching" and p.generation]
    assert gens[:3] == [1, 2, 3] and max(gens) == 30

    # 2. A long run: evaluate answers during it, a second optimise is refused, cancel stops it.
    node.progress.clear()
    long_fut = cl["optimise"].call_async(optimise_request(generations=100000, population=20))
    assert node.spin_until(lambda: any(p.phase == "searching" and p.generation > 2
                                       for p in node.progress), 30.0)
    ev = Evaluate.Request(k=3e5, c=2000.0, shoe_distance=6.5, load=0.0)
    t0 = time.monotonic()
    eres = call(node, cl["evaluate"], ev, timeout=10.0)
    assert eres.success and eres.d1_true > 0 and math.isfinite(eres.d1_surrogate)
    assert eres.f1_coupled < eres.f1_decoupled and time.monotonic() - t0 < 10.0
    second = call(node, cl["optimise"], optimise_request(**FAST), timeout=10.0)
    assert not second.success and "already running" in second.message
    assert not long_fut.done()
    cres = call(node, cl["cancel"], Trigger.Request(), timeout=10.0)
    assert cres.success
    assert node.spin_until(long_fut.done, 15.0)
    assert not long_fut.result().success and "cancel" in long_fut.result().message
    assert node.spin_until(lambda: any(p.phase == "cancelled" for p in node.progress), 5.0)
    again = call(node, cl["cancel"], Trigger.Request())
    assert not again.success and "no optimisation" in again.message


INVALID = [
    (dict(lower=[5e5, 500.0, 6.4], upper=[2e5, 5000.0, 6.7]), "reversed"),
    (dict(lower=[2e5, 500.0, 6.4], upper=[2e5, 5000.0, 6.7]), "empty"),
    (dict(lower=[2e5, 500.0, 6.4]), "both lower and upper"),
    (dict(population=3), "population"),
    (dict(population=1), "population"),
    (dict(mass=float("nan")), "finite"),
    (dict(speed=float("inf")), "finite"),
    (dict(algorithm="ga"), "unknown algorithm"),
    (dict(objective="rms"), "unknown objective"),
    (dict(surrogate="kriging"), "unknown surrogate"),
    (dict(weight=1.5), "weight"),
    (dict(weight=-0.2), "weight"),
    (dict(train_samples=5), "train_samples"),
]


def test_invalid_requests_refused_and_node_keeps_serving(optimiser):
    """Every invalid request gets success = false with its reason; the node keeps serving."""
    from hsehv_msgs.srv import Evaluate

    node, cl = optimiser
    for fields, reason in INVALID:
        res = call(node, cl["optimise"], optimise_request(**fields))
        assert not res.success and reason in res.message, (fields, res.message)
    ev = call(node, cl["evaluate"], Evaluate.Request(k=3e5, c=2000.0, shoe_distance=6.5, load=0.0))
    assert ev.success and ev.d1_true > 0 and math.isnan(ev.d1_surrogate)
    bad = call(node, cl["evaluate"], Evaluate.Request(k=3e5, c=2000.0, shoe_distance=2.0, load=0.0))
    assert not bad.success and "l2" in bad.message
    neg = call(node, cl["evaluate"], Evaluate.Request(k=-1.0, c=2000.0, shoe_distance=6.5, load=0.0))
    assert not neg.success
    assert node.proc.proc.poll() is None
