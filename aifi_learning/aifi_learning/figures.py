"""Figures and tables of the chapter's experiments (CSV + PNG, written atomically)."""

import csv
import io

from aifi_msgs_py.files import atomic_open, atomic_write


def write_csv(path, header, rows):
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(rows)
    return atomic_write(path, buffer.getvalue())


def sharp_turn_curve(payoffs, path_png, path_csv, chapter=(50.0, 110.0)):
    """Figure 6.3: the turning angle of the sharp turn per episode."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    write_csv(path_csv, ['episode', 'turning_angle_deg'],
              [(i + 1, f'{p:.3f}') for i, p in enumerate(payoffs)])
    fig, ax = plt.subplots(figsize=(6.5, 4), dpi=110)
    ax.plot(range(1, len(payoffs) + 1), payoffs, 'o-', ms=3, label='simulated Aifi')
    ax.axhline(chapter[0], color='grey', ls=':', lw=1, label='chapter: start (about 50 deg)')
    ax.axhline(chapter[1], color='grey', ls='--', lw=1, label='chapter: after 50 episodes')
    ax.set_xlabel('episode')
    ax.set_ylabel('turning angle (deg)')
    ax.set_title('Sharp-turn learning (Algorithm 6.1, m = 30, k = 3)')
    ax.legend(fontsize=8, loc='lower right')
    with atomic_open(path_png, 'wb') as handle:
        fig.savefig(handle, format='png')
    plt.close(fig)
    return path_png
