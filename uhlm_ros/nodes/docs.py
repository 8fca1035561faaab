"""The learner sections of msg_docs/controller_node.md, generated from the registry.

``python -m uhlm_ros.nodes.docs`` prints them (each learner's ROS parameter table as the
controller node declares it, :func:`uhlm_ros.params.learner_params`); ``test/test_msg_docs.py``
checks the page holds every learner's every parameter with its default under that learner's
heading. Pure: no rclpy.
"""
from uhlm_ros import learners
from uhlm_ros.params import learner_params


def _type(value):
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'integer'
    if isinstance(value, float):
        return 'double'
    if isinstance(value, (list, tuple)):
        inner = _type(value[0]) if value else 'double'
        return inner + ' array'
    return 'string'


def _fmt(value):
    return '%.6g' % value if isinstance(value, float) else str(value)


def heading(name):
    return '### learner `%s`' % name


def section(name):
    """Markdown heading, label and parameter table of learner ``name``."""
    cls = learners.get(name)
    doc = (cls.__module__ and __import__(cls.__module__, fromlist=['_']).__doc__ or '')
    first = doc.strip().split('\n\n')[0].replace('\n', ' ') if doc else cls.label
    lines = [heading(name), '', first, '']
    table = learner_params(name)
    if not table:
        lines.append('No parameters.')
        return '\n'.join(lines) + '\n'
    lines += ['| name | type | default | range / choices | meaning |', '|---|---|---|---|---|']
    for p in table:
        if p.choices:
            rng = ', '.join('`%s`' % c for c in p.choices)
        elif isinstance(p.default, list):
            rng = '%s .. %s each, at most %s items' % (
                '' if p.min is None else p.min, '' if p.max is None else p.max, p.max_items)
        elif p.min is not None or p.max is not None:
            rng = '%s .. %s' % ('' if p.min is None else p.min, '' if p.max is None else p.max)
        else:
            rng = ''
        lines.append('| `%s` | %s, read-only | `%s` | %s | %s |' % (
            p.name, _type(p.default), _fmt(p.default), rng,
            p.description.replace('|', '\\|')))
    return '\n'.join(lines) + '\n'


def all_sections():
    return '\n'.join(section(n) for n in learners.names())


if __name__ == '__main__':
    print(all_sections())
