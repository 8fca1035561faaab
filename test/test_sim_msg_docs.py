"""msg_docs/sim_node.md documents every parameter (with its default), topic and service."""
import os
import re

import pytest

pytest.importorskip('rclpy')

from sim_node.node import PARAMETERS  # noqa: E402

DOC = os.path.join(os.path.dirname(__file__), '..', 'msg_docs', 'sim_node.md')


def _text():
    with open(DOC) as f:
        return f.read()


@pytest.mark.parametrize('name', sorted(PARAMETERS))
def test_parameter_documented_with_default(name):
    default = PARAMETERS[name].default
    row = re.search(r'^\| `%s` \|[^\n]*' % re.escape(name), _text(), re.M)
    assert row, name
    shown = '%.6g' % default if isinstance(default, float) else str(default)
    assert '`%s`' % shown in row.group(0), (name, shown)


def test_topics_and_services_documented():
    text = _text()
    for name in ('scan', 'odom', '/clock', 'goal_pose', 'current_goal', 'episode', 'collision',
                 'cmd_vel',
                 '~/reset', '~/next_episode', '~/set_paused', '~/doors/<name>/set_open'):
        assert '`%s`' % name in text, name
