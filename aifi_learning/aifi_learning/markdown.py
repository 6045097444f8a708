"""Markdown numbers and tables, shared by the commands' own reports and the generated docs
blocks (:mod:`aifi_learning.reporting`). A core module: no ``rclpy``, no project imports."""

import math


def _finite(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _f(value, digits=1, unit=''):
    """``value`` with ``digits`` decimals (and ``unit``), or an em dash when it is absent."""
    if not _finite(value):
        return '—'
    return f'{value:.{digits}f}{unit}'


def _pct(value):
    return f'{value:.0%}' if _finite(value) else '—'


def _table(header, rows):
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in rows]
    return lines


def settings_changed(summary):
    """' with the simulator's `name` = value, ...' for a result's changed sensor settings
    (its ``sensors``), ' with behaviour_node's `group.name` = value, ...' for its changed
    behaviour settings (its ``behaviour``), ' with the learned sharp turn of
    `summary.json`' for a swim pattern taken from a main job (its ``swim_from``), joined by
    'and'; nothing for none."""
    sensors = summary.get('sensors') or {}
    behaviour = summary.get('behaviour') or {}
    parts = ['the simulator\'s ' + ', '.join(f'`{k}` = {v:g}' for k, v in sensors.items())] \
        if sensors else []
    if behaviour:
        parts.append('behaviour_node\'s ' + ', '.join(f'`{k}` = {v:g}'
                                                      for k, v in behaviour.items()))
    if summary.get('swim_from'):
        parts.append(f'the learned sharp turn of `{summary["swim_from"]}`')
    return ' with ' + ' and '.join(parts) if parts else ''
