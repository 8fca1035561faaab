"""The model library is pure numpy: importing it must not import rclpy."""
import subprocess
import sys


def test_models_do_not_import_rclpy():
    code = ('import sys, uhlm_ros.models, uhlm_ros.models.state, uhlm_ros.demo; '
            'assert "rclpy" not in sys.modules, "rclpy imported"; print("ok")')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'
