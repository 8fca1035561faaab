"""The installed package is where `ros2 run` and the ament index look for it, in either layout.

`make test` checks the pip layout (<venv>/lib/uhlm_ros/), `colcon test` the colcon one
(<ws>/install/uhlm_ros/lib/uhlm_ros/): conftest.package_prefix() picks the one in use. The
package.xml and LICENSE checks read the source tree.
"""
import ast
import os
import re
import stat
import subprocess
import sys
import xml.etree.ElementTree as ET

from ament_index_python import get_package_prefix, get_package_share_directory
import pytest

from conftest import executable, package_prefix

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), '..'))
NODES = ('sim_node', 'controller_node', 'critic_node')


def setup_py_table(name):
    """A literal table (EXECUTABLES, ALIASES, EXTRAS) of setup.py, read without running it."""
    with open(os.path.join(ROOT, 'setup.py')) as f:
        tree = ast.parse(f.read())
    for node in tree.body:
        if isinstance(node, ast.Assign) and [t.id for t in node.targets] == [name]:
            if isinstance(node.value, ast.DictComp):    # ALIASES: evaluate the comprehension
                return eval(compile(ast.Expression(node.value), 'setup.py', 'eval'), {})
            return ast.literal_eval(node.value)
    raise AssertionError('setup.py defines no %s' % name)


def package_xml():
    return ET.parse(os.path.join(ROOT, 'package.xml')).getroot()


def test_ament_index_has_package(monkeypatch):
    prefix = package_prefix()
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(
        [os.environ.get('AMENT_PREFIX_PATH', ''), sys.prefix]))
    assert get_package_prefix('uhlm_ros') == prefix
    share = get_package_share_directory('uhlm_ros')
    for name in ('package.xml', 'LICENSE', os.path.join('worlds', 'one_obstacle.yaml'),
                 os.path.join('msg_docs', 'sim_node.md'),
                 os.path.join('foxglove', 'uhlm_graph.json')):
        assert os.path.isfile(os.path.join(share, name)), name


def test_lib_holds_exactly_the_executables_table():
    """`ros2 run uhlm_ros NAME` runs <prefix>/lib/uhlm_ros/NAME; the same names in both layouts."""
    table = setup_py_table('EXECUTABLES')
    assert set(NODES) | {'uhlm_graph', 'uhlm_experiments', 'uhlm_demo'} == set(table)
    assert all(re.fullmatch('[a-z][a-z0-9_]*', name) for name in table)       # snake_case
    lib = os.path.join(package_prefix(), 'lib', 'uhlm_ros')
    assert sorted(os.listdir(lib)) == sorted(table), lib
    for name, module in table.items():
        path = executable(name)
        assert os.stat(path).st_mode & stat.S_IXUSR, path
        with open(path) as f:
            assert 'from %s import main' % module in f.read(), path


@pytest.mark.parametrize('name', ['uhlm_graph', 'uhlm_experiments'])
def test_a_tool_runs_through_its_lib_executable(name):
    """What `ros2 run uhlm_ros uhlm_graph --help` does: the launcher starts the tool."""
    proc = subprocess.run([executable(name), '--help'], capture_output=True, text=True,
                          timeout=60, cwd='/')
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith('usage:'), proc.stdout


def test_a_launcher_runs_the_installed_package_not_the_working_directory(tmp_path):
    """A launcher started from a source checkout does not import that checkout's modules."""
    shadow = tmp_path / 'uhlm_ros'
    shadow.mkdir()
    (shadow / '__init__.py').write_text('raise SystemExit("imported the working directory")\n')
    proc = subprocess.run([executable('uhlm_graph'), '--help'], capture_output=True, text=True,
                          timeout=60, cwd=str(tmp_path))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_pip_puts_only_the_tool_aliases_on_path():
    """pip: the nodes are only in <venv>/lib/uhlm_ros/; bin/ has the hyphenated tool aliases."""
    if package_prefix() != sys.prefix:
        pytest.skip('colcon layout (%s): its lib/uhlm_ros is checked above' % package_prefix())
    aliases = setup_py_table('ALIASES')
    assert set(aliases) == {'uhlm-graph', 'uhlm-experiments', 'uhlm-demo'}
    bin_dir = os.path.join(sys.prefix, 'bin')
    for name in NODES + tuple(setup_py_table('EXECUTABLES')):
        if name not in aliases:
            assert not os.path.exists(os.path.join(bin_dir, name)), name
    for alias in aliases:
        assert os.access(os.path.join(bin_dir, alias), os.X_OK), alias


# package.xml names of the third-party modules imported (rosdep keys); ROS packages keep
# their own names. pymunk and mcap have no rosdep key (pip installs them); the extras' modules
# are optional (pip only).
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'scipy': 'python3-scipy',
               'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm',
               'pytest': 'python3-pytest', 'hypothesis': 'python3-hypothesis',
               'websocket': 'python3-websocket'}
NO_KEY = {'pymunk', 'mcap'}
# tf2_msgs: the sim publishes tf where a ROS install has it (sim_node/tf_wire.py), never needs it
OPTIONAL = {'dask', 'distributed', 'gymnasium', 'sklearn', 'stable_baselines3', 'torch',
            'foxglove', 'tf2_msgs'}
OWN = {'uhlm_ros', 'sim_node', 'fuzz'} | {f[:-3] for f in os.listdir(os.path.dirname(__file__))
                                          if f.endswith('.py')}        # conftest, test_*
# What the tests run without importing: pytest.ini's `timeout` (pytest-timeout), test_lint.py.
TEST_TOOLS = {'python3-pytest-timeout', 'python3-flake8', 'python3-flake8-import-order'}


def imported_packages(*dirs):
    """package.xml names of every module imported anywhere (lazy imports too) under dirs."""
    found = set()
    for d in dirs:
        for base, _, files in os.walk(os.path.join(ROOT, d)):
            for fname in files:
                if not fname.endswith('.py'):
                    continue
                with open(os.path.join(base, fname)) as f:
                    tree = ast.parse(f.read())
                for node in ast.walk(tree):
                    if isinstance(node, ast.Import):
                        names = [a.name for a in node.names]
                    elif isinstance(node, ast.ImportFrom) and not node.level:
                        names = [node.module]
                    else:
                        continue
                    for top in {n.split('.')[0] for n in names}:
                        if top in sys.stdlib_module_names or top in OWN | NO_KEY | OPTIONAL:
                            continue
                        found.add(ROSDEP_KEYS.get(top, top))
    return found


def test_package_xml_depends_match_the_imports():
    root = package_xml()
    assert root.get('format') == '3'
    assert root.find('export/build_type').text == 'ament_python'
    exec_deps = {e.text for e in root.findall('exec_depend')}
    test_deps = {e.text for e in root.findall('test_depend')}
    code = imported_packages('uhlm_ros', 'sim_node')
    tests = imported_packages('test')
    assert exec_deps == code, 'exec_depend %s, imported %s' % (sorted(exec_deps), sorted(code))
    assert test_deps == (tests - exec_deps) | TEST_TOOLS, sorted(test_deps)


def test_license_matches_package_xml_and_setup_py():
    assert package_xml().find('license').text == 'Apache-2.0'
    with open(os.path.join(ROOT, 'LICENSE')) as f:
        text = f.read()
    assert 'Apache License' in text and 'Version 2.0, January 2004' in text
    assert 'END OF TERMS AND CONDITIONS' in text                # the full text
    with open(os.path.join(ROOT, 'setup.py')) as f:
        assert "license='Apache-2.0'" in f.read()


def test_extras_are_pinned_as_in_requirements():
    """setup.py's extras (and colcon's 'test' extra) pin what requirements.txt pins."""
    pins = {}
    for path in ('requirements.txt', 'requirements-sb3.txt'):     # [sb3]: its own file
        with open(os.path.join(ROOT, path)) as f:
            for line in f:
                line = line.split('#')[0].strip()
                if line:
                    name, version = line.split('==')
                    pins[re.sub(r'\[.*\]', '', name).lower()] = version
    extras = setup_py_table('EXTRAS')
    assert 'pytest' in ' '.join(extras['test'])             # what makes colcon test run pytest
    for requirement in sum(extras.values(), []):
        name, version = requirement.split('==')
        assert pins.get(re.sub(r'\[.*\]', '', name).lower()) == version, requirement
