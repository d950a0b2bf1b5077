"""Figures of the report: tick labels of a narrow Pareto front do not overlap."""

from __future__ import annotations

import numpy as np
import pytest

matplotlib = pytest.importorskip('matplotlib')
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from hsehv_bringup.report import readable_axes  # noqa: E402


def _overlaps(fig, ax) -> int:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    count = 0
    for axis in (ax.xaxis, ax.yaxis):
        boxes = [
            t.get_window_extent(renderer) for t in axis.get_ticklabels() if t.get_visible() and t.get_text()
        ]
        count += sum(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])
    return count


@pytest.mark.parametrize('span', [2e-5, 3e-3, 0.05])
def test_front_tick_labels_do_not_overlap(span):
    d1 = 0.0403175 + span * np.linspace(0.0, 1.0, 300) ** 2
    f1 = np.linspace(5.64, 5.745, 300)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.scatter(d1, f1, s=12)
    plain = _overlaps(fig, ax)
    readable_axes(ax)
    assert _overlaps(fig, ax) == 0
    plt.close(fig)
    if span == 2e-5:
        assert plain > 0  # the default ticks of the demo's old front did overlap


def test_before_and_after_traces_share_one_acceleration_scale():
    """The 'after' trip vibrates ten times less: both panels still show the same y range."""
    from types import SimpleNamespace

    from hsehv_bringup.report import before_after_figure

    t = np.linspace(0.0, 20.0, 2001)

    def trip(name, amplitude):
        rq = SimpleNamespace(
            boundary_times=[2.0, 8.0, 12.0, 18.0],
            y=SimpleNamespace(max_peak_to_peak=2 * amplitude, a95_peak_to_peak=1.5 * amplitude),
        )
        return {
            'name': name,
            'state': {'trip_time': t, 'floor_acceleration': amplitude * np.sin(7 * t)},
            'bag_result': rq,
        }

    fig = before_after_figure(trip('before', 0.2), trip('after', 0.02))
    try:
        top, bottom = fig.axes[:2]
        fig.canvas.draw()
        assert top.get_ylim() == bottom.get_ylim()
        assert top.get_ylim()[1] >= 0.2 and top.get_xlim() == bottom.get_xlim()
    finally:
        plt.close(fig)
