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
    return learning_curve(payoffs, path_png, path_csv, 'turning_angle_deg', 'turning angle (deg)',
                          'Sharp-turn learning (Algorithm 6.1, m = 30, k = 3)',
                          [(chapter[0], ':', 'chapter: start (about 50 deg)'),
                           (chapter[1], '--', 'chapter: after 50 episodes')])


def learning_curve(payoffs, path_png, path_csv, column, ylabel, title, references=()):
    """The payoff E[r_t] per episode of an Algorithm 6.1 learning; ``references`` are
    horizontal lines (value, line style, label)."""
    plt = pyplot()
    write_csv(path_csv, ['episode', column],
              [(i + 1, f'{p:.6g}') if abs(p) < 1 else (i + 1, f'{p:.3f}')
               for i, p in enumerate(payoffs)])
    fig, ax = plt.subplots(figsize=(6.5, 4), dpi=110)
    ax.plot(range(1, len(payoffs) + 1), payoffs, 'o-', ms=3, label='simulated Aifi')
    for value, style, label in references:
        ax.axhline(value, color='grey', ls=style, lw=1, label=label)
    ax.set_xlabel('episode')
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8, loc='lower right')
    return save_figure(fig, path_png)


def pyplot():
    """matplotlib's pyplot on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path_png):
    """Write ``fig`` as a PNG at ``path_png`` atomically, close it; return the path."""
    with atomic_open(path_png, 'wb') as handle:
        fig.savefig(handle, format='png')
    pyplot().close(fig)
    return path_png


def _draw_tank(ax, tank, offset=None):
    ax.plot([0, tank.length, tank.length, 0, 0], [0, 0, tank.width, tank.width, 0], 'k-', lw=1.5)
    if offset is not None:
        ax.plot([offset, tank.length - offset, tank.length - offset, offset, offset],
                [offset, offset, tank.width - offset, tank.width - offset, offset], 'k--', lw=1,
                label='desired path')
    plt = pyplot()
    for obstacle in tank.static_obstacles:
        shade = '0.4' if obstacle.top is None else '0.8'   # submerged: lighter
        if hasattr(obstacle, 'radius'):
            ax.add_patch(plt.Circle((obstacle.x, obstacle.y), obstacle.radius, color=shade))
        else:
            ax.add_patch(plt.Polygon(obstacle.corners(), closed=True, color=shade))
    ax.set_xlim(-0.1, tank.length + 0.1)
    ax.set_ylim(-0.1, tank.width + 0.1)
    ax.set_aspect('equal')


def learning_trajectories(records, tank, offset, path_png, path_csv):
    """Figure 6.5: the fish's trajectory in trips during learning, with the desired path."""
    kept = [r for r in records if r.track]
    write_csv(path_csv, ['trip', 't', 'x', 'y', 'yaw'],
              [(r.trip, f'{t:.2f}', f'{x:.4f}', f'{y:.4f}', f'{yaw:.4f}')
               for r in kept for t, x, y, yaw in r.track])
    plt = pyplot()
    columns = min(3, max(1, len(kept)))
    rows = max(1, -(-len(kept) // columns))
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.2 * rows), dpi=100,
                             squeeze=False)
    for ax in axes.flat[len(kept):]:
        ax.axis('off')
    for r, ax in zip(kept, axes.flat):
        _draw_tank(ax, tank, offset)
        xs, ys = [p[1] for p in r.track], [p[2] for p in r.track]
        ax.plot(xs, ys, '-', lw=1.2, color='tab:blue')
        ax.plot(xs[:1], ys[:1], 'o', color='tab:green', ms=4)
        ax.set_title(f'trip {r.trip}: RMS {r.rms:.2f}, {r.bumps} bumps', fontsize=9)
        ax.tick_params(labelsize=7)
    fig.suptitle('Trajectories during Q-learning (dashed: desired path; '
                 'alpha 0.5, gamma 0.3, epsilon 0.01)', fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path_png)


def rms_curve(records, path_png, path_csv, window=50):
    """Figure 6.6: RMS error (position + heading part) against learning trips."""
    write_csv(path_csv, ['trip', 'rms', 'rms_position_m', 'rms_heading_rad', 'bumps'],
              [(r.trip, f'{r.rms:.4f}', f'{r.rms_position:.4f}', f'{r.rms_heading:.4f}',
                r.bumps) for r in records])
    plt = pyplot()
    trips = [r.trip for r in records]
    rms = [r.rms for r in records]
    fig, ax = plt.subplots(figsize=(6.5, 4), dpi=110)
    ax.plot(trips, rms, '.', ms=3, color='tab:blue', alpha=0.5, label='RMS error of a trip')
    k = 10
    if len(rms) >= k:
        mean = [sum(rms[i - k:i]) / k for i in range(k, len(rms) + 1)]
        ax.plot(trips[k - 1:], mean, '-', color='tab:blue', lw=1.5, label=f'mean of {k} trips')
    if len(rms) >= 2 * window:
        first, last = sum(rms[:window]) / window, sum(rms[-window:]) / window
        ax.hlines(first, trips[0], trips[window - 1], colors='tab:red', label=f'first {window}: '
                  f'{first:.2f}')
        ax.hlines(last, trips[-window], trips[-1], colors='tab:green',
                  label=f'last {window}: {last:.2f} ({last / first:.0%})')
    ax.set_xlabel('learning trip (50 steps each)')
    ax.set_ylabel('RMS error (m + rad)')
    ax.set_title('RMS error to the desired path during Q-learning')
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path_png)


def lap_figure(track, tank, offset, path_png, path_csv, every=3.0, title=None):
    """Figure 6.7: one lap of the tank, position and heading every ``every`` seconds."""
    t0 = track[0].stamp
    points, next_t = [], 0.0
    for o in track:
        if o.stamp - t0 >= next_t - 1e-9:
            points.append(o)
            next_t += every
    write_csv(path_csv, ['t', 'x', 'y', 'yaw'],
              [(f'{o.stamp - t0:.2f}', f'{o.x:.4f}', f'{o.y:.4f}', f'{o.yaw:.4f}')
               for o in points])
    import math
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 5), dpi=110)
    _draw_tank(ax, tank, offset)
    ax.plot([o.x for o in track], [o.y for o in track], '-', color='0.7', lw=0.8)
    ax.plot([o.x for o in points], [o.y for o in points], 'o', ms=4, mfc='none',
            color='tab:blue')
    ax.quiver([o.x for o in points], [o.y for o in points],
              [math.cos(o.yaw) for o in points], [math.sin(o.yaw) for o in points],
              angles='xy', scale_units='xy', scale=8, width=0.004, color='tab:blue')
    ax.annotate('S', (track[0].x, track[0].y), xytext=(5, 5), textcoords='offset points')
    ax.annotate('E', (track[-1].x, track[-1].y), xytext=(5, 5), textcoords='offset points')
    ax.set_title(title or f'One lap of the tank (points every {every:g} s)', fontsize=10)
    ax.legend(fontsize=8, loc='upper right')
    fig.tight_layout()
    return save_figure(fig, path_png)
