"""msg_docs names every parameter and topic the learning-side nodes have."""
import os
import re

import pytest

from uhlm_ros.params import CRITIC_PARAMS, model_params, RUNTIME_PARAMS

DOCS = os.path.join(os.path.dirname(__file__), '..', 'msg_docs')


def _doc(name):
    with open(os.path.join(DOCS, name)) as f:
        return f.read()


@pytest.mark.parametrize('page,table', [('controller_node.md', RUNTIME_PARAMS + model_params()),
                                        ('critic_node.md', CRITIC_PARAMS)])
def test_every_parameter_documented_with_its_default(page, table):
    text = _doc(page)
    for p in table:
        row = re.search(r'^\| `%s` \|[^\n]*' % re.escape(p.name), text, re.M)
        assert row, '%s: parameter %s is not documented' % (page, p.name)
        default = '%.6g' % p.default if isinstance(p.default, float) else str(p.default)
        assert '`%s`' % default in row.group(0), '%s: default of %s is not %s' % (
            page, p.name, default)


@pytest.mark.parametrize('page,topics', [
    ('controller_node.md', ('scan', 'odom', 'current_goal', 'award', 'cmd_vel',
                            'uhlm/steps', 'uhlm/cluster_markers', '/diagnostics', '/clock',
                            '~/save_model')),
    ('critic_node.md', ('scan', 'odom', 'current_goal', 'award'))])
def test_every_topic_documented(page, topics):
    text = _doc(page)
    for topic in topics:
        assert '`%s`' % topic in text, '%s: %s missing' % (page, topic)
