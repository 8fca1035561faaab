"""``bug2``: the textbook Bug2 (Lumelsky and Stepanov), no learning, registered from
:mod:`uhlm_ros.navigation.bug2` (see there): it acts at every step (``controls_all``)."""
from uhlm_ros.learners import register
from uhlm_ros.learners.base import Learner, ParamDoc
from uhlm_ros.navigation.bug2 import Bug2Learner


@register('bug2', 'no learning: the textbook Bug2 on the same sensors and actions')
class Bug2(Bug2Learner, Learner):
    """Bug2 as a registered learner (its behaviour is Bug2Learner's)."""

    learns = False
    PARAMS = {'m_line_tolerance': ParamDoc('Bug2: distance (m) to the m-line that counts as '
                                           'on it (must exceed half a step, 0.125 m).',
                                           min=0.13, max=10.0)}

    def __init__(self, m_line_tolerance=0.2):
        Bug2Learner.__init__(self, m_line_tolerance)

    @property
    def n_clusters(self):
        return 0
