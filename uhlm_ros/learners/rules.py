"""``rules``: no learning; the hybrid policy's goal-seeking rule also acts in the model zone."""
from uhlm_ros.learners import register
from uhlm_ros.learners.base import Learner


@register('rules', 'no learning: the goal-seeking rule acts in the model zone too')
class RulesLearner(Learner):
    """No model: ``predict`` returns None, so the rules decide every step."""

    learns = False

    def __init__(self):
        pass
