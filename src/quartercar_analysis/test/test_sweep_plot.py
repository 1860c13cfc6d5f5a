"""A sweep's plot: one colour per line, no two alike, and its legend off the data."""
import itertools

import matplotlib.colors
import numpy as np

from quartercar_analysis import sweep_plot


def test_every_line_has_a_colour_of_its_own_and_the_legend_is_outside_the_axes(tmp_path, monkeypatch):
    figures, close = [], sweep_plot.plt.close
    monkeypatch.setattr(sweep_plot.plt, "close", figures.append)  # left open to inspect
    names = ("pi", "report_pid", "lqr", "my_controller", "another")
    rows = [{"controller": c, "ks": ks, "m": ks * (1 + i)} for i, c in enumerate(names) for ks in (9000.0, 18000.0)]
    sweep_plot.plot_sweep(rows, "ks", "m", str(tmp_path / "m.png"))
    [fig] = figures
    [ax] = fig.axes
    colours = [matplotlib.colors.to_rgb(line.get_color()) for line in ax.get_lines()]
    assert len(colours) == len(names)
    for a, b in itertools.combinations(colours, 2):
        assert np.linalg.norm(np.subtract(a, b)) >= 0.25, (a, b)
    assert ax.get_legend() is None and len(fig.legends) == 1
    assert [t.get_text() for t in fig.legends[0].get_texts()][:2] == ["PI 2044/29116", "report's PID, on x1 − x2"]
    close(fig)
