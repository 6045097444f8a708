"""The figure of the vertical MDP's learning (``aifi learn-vertical``)."""

from aifi_learning.plots.figures import pyplot, save_figure, write_csv


def _along_wall(track, y_max):
    """(x, depth) of the camera track while the fish is along the wall y = 0 heading +x."""
    return [(x, depth) for _, x, y, depth in track if y < y_max]


def vertical_figure(summary, trips, deployed, control, tank, path_png, path_csv):
    """Left: strikes and return per learning trip. Right: depth along the wall over the
    tank's profile (the submerged obstacles' tops), the HOLD control against the learned
    table's first greedy trip."""
    plt = pyplot()
    write_csv(path_csv, ['trip', 'strikes', 'return'],
              [(t.trip, t.strikes, t.total_reward) for t in trips])
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
    n = [t.trip + 1 for t in trips]
    left.plot(n, [t.total_reward for t in trips], 'o-', ms=3, label='return of the trip')
    left.plot(n, [t.strikes for t in trips], 's-', ms=3, color='tab:red',
              label='strikes (bumps) in the trip')
    for scores, style, label in ((summary['deployed'], '-', 'learned, greedy'),
                                 (summary['hold_control'], ':', 'control: HOLD always')):
        left.axhline(scores['mean_strikes'], color='tab:red', ls=style, lw=1,
                     label=f'{label}: mean strikes {scores["mean_strikes"]:.1f}')
    left.set_xlabel('learning trip')
    left.set_title('Vertical MDP, Q-learning (eq. 6.15)')
    left.legend(fontsize=7)
    for obstacle in tank.submerged_obstacles:
        x0, x1 = obstacle.x - obstacle.length / 2, obstacle.x + obstacle.length / 2
        right.fill_between([x0, x1], [obstacle.top] * 2, [tank.depth] * 2, color='0.8')
    y_max = max(o.y + o.width / 2 for o in tank.submerged_obstacles)
    for trip, style, label in ((control[0], 'tab:red', 'HOLD always (control)'),
                               (deployed[0], 'tab:blue', 'learned table, greedy')):
        points = _along_wall(trip.track, y_max)
        right.plot([x for x, _ in points], [d + 0.1 for _, d in points], '.', ms=1.5,
                   color=style, label=f"{label}: the fish's underside, {trip.strikes} strikes")
    right.axhline(summary['config']['task_depth'] + 0.1, color='grey', ls='--', lw=1,
                  label="underside at the task's depth")
    right.set_xlim(0, tank.length)
    right.set_ylim(tank.depth, 0)
    right.set_xlabel('x along the wall y = 0 (m)')
    right.set_ylabel('depth (m)')
    right.set_title('Passing the step and the ledge (submerged_step)')
    right.legend(fontsize=7, loc='lower left')
    fig.tight_layout()
    return save_figure(fig, path_png)
