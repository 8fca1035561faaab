"""msg_docs names every parameter and topic the learning-side nodes have."""
import os
import re

import pytest

from uhlm_ros import learners
from uhlm_ros.nodes.docs import heading, node_tables, section
from uhlm_ros.params import CRITIC_NODE_PARAMS, learner_params, RUNTIME_PARAMS

DOCS = os.path.join(os.path.dirname(__file__), '..', 'msg_docs')


def _doc(name):
    with open(os.path.join(DOCS, name)) as f:
        return f.read()


def _check_rows(page, text, table):
    for p in table:
        row = re.search(r'^\| `%s` \|[^\n]*' % re.escape(p.name), text, re.M)
        assert row, '%s: parameter %s is not documented' % (page, p.name)
        default = '%.6g' % p.default if isinstance(p.default, float) else str(p.default)
        assert '`%s`' % default in row.group(0), '%s: default of %s is not %s' % (
            page, p.name, default)


@pytest.mark.parametrize('page,table', [('controller_node.md', RUNTIME_PARAMS),
                                        ('critic_node.md', CRITIC_NODE_PARAMS)])
def test_every_parameter_documented_with_its_default(page, table):
    _check_rows(page, _doc(page), table)


BUILTIN = [n for n in learners.names()
           if learners.get(n).__module__.startswith('uhlm_ros.learners.')]


@pytest.mark.parametrize('name', BUILTIN)
def test_every_learner_parameter_documented_under_its_learner(name):
    text = _doc('controller_node.md')
    start = text.find(heading(name) + '\n')
    assert start >= 0, 'controller_node.md: no section for learner %s' % name
    nxt = text.find('\n### ', start + 1)
    _check_rows('controller_node.md (%s)' % name, text[start:nxt if nxt > 0 else None],
                learner_params(name))
    assert '`%s`' % name in text.split('## Learners')[0]     # in the learner row's choices


@pytest.mark.parametrize('page,topics', [
    ('controller_node.md', ('scan', 'odom', 'current_goal', 'award', 'cmd_vel',
                            'uhlm/steps', 'uhlm/cluster_markers', '/diagnostics', '/clock',
                            '~/save_model')),
    ('critic_node.md', ('scan', 'odom', 'current_goal', 'award', 'award_components'))])
def test_every_topic_documented(page, topics):
    text = _doc(page)
    for topic in topics:
        assert '`%s`' % topic in text, '%s: %s missing' % (page, topic)


@pytest.mark.parametrize('page', ['controller_node.md', 'critic_node.md'])
def test_the_node_tables_are_the_generated_ones(page):
    """msg_docs holds each parameter row exactly as the node declares it (name, type, default,
    range, description): ``python -m uhlm_ros.nodes.docs`` regenerates them."""
    text = _doc(page)
    for line in node_tables()[page].splitlines():
        assert line in text, '%s: not as generated: %s' % (page, line)


@pytest.mark.parametrize('name', BUILTIN)
def test_every_learner_section_is_the_generated_one(name):
    text = _doc('controller_node.md')
    for line in section(name).splitlines():
        assert line in text, 'controller_node.md (%s): not as generated: %s' % (name, line)
