"""The parameter tables of msg_docs, generated from the tables the nodes declare.

``python -m uhlm_ros.nodes.docs`` prints (``--write msg_docs``: rewrites) the controller's
run-time table
(:data:`uhlm_ros.params.RUNTIME_PARAMS`), the critic's (:data:`uhlm_ros.params.CRITIC_NODE_PARAMS`)
and each learner's section (its table as the controller declares it,
:func:`uhlm_ros.params.learner_params`); ``test/test_msg_docs.py`` checks the pages hold every
row exactly as generated. Pure: no rclpy.
"""
import os
import sys

from uhlm_ros import learners
from uhlm_ros.params import CRITIC_NODE_PARAMS, learner_params, RUNTIME_PARAMS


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
    lines += table_lines(table)
    return '\n'.join(lines) + '\n'


HEADER = ['| name | type | default | range / choices | meaning |', '|---|---|---|---|---|']


def row(p):
    """The markdown row of parameter ``p``."""
    choices = p.all_choices()
    if p.choices_from is not None:      # the built-in learners (not those a test registers)
        rng = 'a registered learner: ' + ', '.join('`%s`' % c for c in builtin())
    elif choices:
        rng = ', '.join('`%s`' % c for c in choices)
    elif isinstance(p.default, list):
        rng = '%s .. %s each, at most %s items' % (
            '' if p.min is None else p.min, '' if p.max is None else p.max, p.max_items)
    elif p.min is not None or p.max is not None:
        rng = '%s .. %s' % ('' if p.min is None else p.min, '' if p.max is None else p.max)
    else:
        rng = p.constraint
    return '| `%s` | %s%s | `%s` | %s | %s |' % (
        p.name, _type(p.default), ', read-only' if p.read_only else '', _fmt(p.default), rng,
        p.description.replace('|', '\\|'))


def table_lines(rows):
    """The markdown table of ``rows``: header and one row each."""
    return HEADER + [row(p) for p in rows]


def node_tables():
    """{page: markdown table} of the node tables (controller run-time, critic)."""
    return {'controller_node.md': '\n'.join(table_lines(RUNTIME_PARAMS)),
            'critic_node.md': '\n'.join(table_lines(CRITIC_NODE_PARAMS))}


def builtin():
    """The learners this package registers, in registry order."""
    return [n for n in learners.names()
            if learners.get(n).__module__.startswith('uhlm_ros.learners.')]


def all_sections():
    return '\n'.join(section(n) for n in builtin())


def _replace_table(text, anchor, table):
    """``text`` with the markdown table after ``anchor`` replaced by ``table``."""
    start = text.index('| name | type |', text.index(anchor))
    end = start
    for line in text[start:].split('\n'):
        if not line.startswith('|'):
            break
        end += len(line) + 1
    return text[:start] + table + '\n' + text[end:]


def write_pages(folder):
    """Rewrite the generated parts of controller_node.md and critic_node.md in ``folder``: the
    node tables and the learner sections (everything from the first learner heading to the
    next ``## `` section)."""
    tables = node_tables()
    for page, anchor in (('controller_node.md', 'Run-time parameters'),
                         ('critic_node.md', '## Parameters')):
        path = os.path.join(folder, page)
        with open(path) as f:
            text = _replace_table(f.read(), anchor, tables[page])
        if page == 'controller_node.md':
            start = text.index('### learner `')
            end = text.find('\n## ', start)
            text = text[:start] + all_sections().rstrip('\n') + '\n' + \
                (text[end:] if end >= 0 else '')
        with open(path, 'w') as f:
            f.write(text)


if __name__ == '__main__':
    if sys.argv[1:2] == ['--write']:     # python -m uhlm_ros.nodes.docs --write msg_docs
        write_pages(sys.argv[2] if len(sys.argv) > 2 else 'msg_docs')
    else:
        for page, text in node_tables().items():
            print('%s\n\n%s\n' % (page, text))
        print(all_sections())
