"""The paper's models in pure numpy (no rclpy): MLP/EBP/EBPP, ART-2, MLP-ART2, MLP-RL, MLP-ART-RL.

Every learner used by the navigation layer has the same shape: predict(x) -> output vector (no
state change) and learn(x, award, y=None) -> StepInfo.
"""
from uhlm_ros.models.art2 import ART2
from uhlm_ros.models.common import StepInfo
from uhlm_ros.models.mlp import ebp_phi, ebpp_phi, EBPP_VARIANTS, MLP, PlainMLPLearner
from uhlm_ros.models.mlp_art2 import MLPART2
from uhlm_ros.models.mlp_art_rl import BRANCHES, MLPARTRL
from uhlm_ros.models.mlp_rl import MLPRL
from uhlm_ros.models.state import FORMAT_VERSION, load_model, ModelFileError, save_model
from uhlm_ros.models.teacher import SOMTeacher, Teacher, TeacherOutcome

__all__ = [
    'ART2', 'BRANCHES', 'EBPP_VARIANTS', 'FORMAT_VERSION', 'MLP', 'MLPART2', 'MLPARTRL', 'MLPRL',
    'ModelFileError', 'PlainMLPLearner', 'SOMTeacher', 'StepInfo', 'Teacher', 'TeacherOutcome',
    'ebp_phi', 'ebpp_phi', 'load_model', 'save_model',
]
