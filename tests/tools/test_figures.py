"""Change-point labels in the figures: each at its own line, none overlapping another."""

from __future__ import annotations

import itertools

import numpy as np


def _boxes(times, labels):
    from mrfob_tools import figures  # matplotlib: not at collection, in every xdist worker

    fig, ax = figures.plt.subplots(figsize=(7.0, 1.9))
    t = np.linspace(0.0, 18.0, 100)
    ax.plot(t, np.sin(t))
    ax.set_xlim(-0.9, 18.9)
    rows = figures._label_switches(ax, times, labels)
    renderer = fig.canvas.get_renderer()
    texts = {a.get_text(): a.get_window_extent(renderer) for a in ax.texts if a.get_text()}
    lines = {lab: ax.transData.transform((tc, 0.0))[0] for tc, lab in zip(times, labels,
                                                                         strict=True)}
    figures.plt.close(fig)
    return rows, texts, lines


def test_close_change_points_get_rows_of_their_own_and_never_overlap():
    """Labels 0.05 s apart stack in rows; no two boxes intersect; each touches its own line."""
    labels = ['J_r 0.154 \u2192 0.2', 'f_r 0.26 \u2192 0', 'omega_q 125.7 \u2192 251.3',
              'J_e 0.001 \u2192 1, d_e 0.1414 \u2192 20, k_e 5 \u2192 100', 'P := 7',
              'D := 0.05']
    times = [4.0, 4.05, 4.1, 15.0, 17.9, 17.95]
    rows, texts, lines = _boxes(times, labels)
    assert sorted(texts) == sorted(labels)
    assert rows >= 3  # three labels within 0.1 s cannot share a row
    for (a, box_a), (b, box_b) in itertools.combinations(texts.items(), 2):
        assert not box_a.overlaps(box_b), (a, b)
    for label, box in texts.items():
        x = lines[label]
        assert min(abs(box.x0 - x), abs(box.x1 - x)) < 3.0, label  # at its line [px]
    # Far-apart change points share the lowest row.
    rows, texts, _ = _boxes([2.0, 10.0], ['k_e 5 \u2192 100', 'k_e 100 \u2192 5'])
    assert rows == 1 and texts['k_e 5 \u2192 100'].y0 == texts['k_e 100 \u2192 5'].y0
