"""The ROS packages are releasable: licence, and every import declared in package.xml.

Each package's ``package.xml`` is parsed with catkin_pkg (what bloom and rosdep read), and the
imports of its Python files (an ``ast`` walk, function-level imports included) are mapped to
rosdep keys:

- the package's modules need an ``exec_depend`` (or ``depend``) per import,
- its ``test/`` files a ``test_depend`` or an exec dependency,
- an import of the standard library needs nothing, and ``setuptools`` (imported by
  ``setup.py``) comes with the ``ament_python`` build type,
- a third-party library maps through `THIRD_PARTY` to its rosdep key; an import of anything
  else must be a ROS package (found in the ament index), whose key is its own name.

So a new import without its dependency fails here, and so does a declared dependency that
nothing imports, unless `DECLARED_WITHOUT_IMPORT` says why it is needed.
"""

import ast
import sys
from functools import cache
from pathlib import Path

import pytest
from ament_index_python.packages import PackageNotFoundError, get_package_prefix
from catkin_pkg.package import Package, parse_package

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros2_ws' / 'src'
PACKAGES = sorted(p.parent.name for p in SRC.glob('*/package.xml'))
LICENSE_ID = 'Apache-2.0'  # SPDX identifier of the text in LICENSE

#: Top-level import name -> rosdep key (rosdistro's rosdep/python.yaml).
THIRD_PARTY = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'pytest': 'python3-pytest',
    'catkin_pkg': 'python3-catkin-pkg',
    'rosbags': 'python3-rosbags-pip',  # a pip key: rosbags is on PyPI only
    # No key installs the mcap library by itself: mcap-ros2-support (a pip key) requires it,
    # and mcap requires zstandard, which has no key of its own either.
    'mcap': 'mcap-ros2-support',
    'mcap_ros2': 'mcap-ros2-support',
    'zstandard': 'mcap-ros2-support',
    # rosbags requires backports.zstd (its zstd before Python 3.14): its key brings it
    'backports': 'python3-rosbags-pip',
}
#: Provided by the build type, needing no declaration.
BUILD_TYPE_PROVIDES = {'setuptools'}
#: Standard library in newer Pythons than this one (imported as a fallback there): zstd
#: moved into the standard library as compression.zstd in Python 3.14.
NEWER_STDLIB = {'compression'}
#: Declared dependencies that no Python file of the package imports, and why they are needed.
DECLARED_WITHOUT_IMPORT = {
    ('flexlink_msgs', 'std_msgs'): 'the .msg files use std_msgs/Header',
    ('flexlink_msgs', 'builtin_interfaces'): 'ModalEstimate.msg uses builtin_interfaces/Time',
    ('flexlink_msgs', 'rosidl_default_runtime'): 'runtime of the generated message code',
    ('flexlink_tools', 'flexlink_msgs'):
        'bag_types reads its .msg files from the share directory (ament index)',
    ('flexlink_tools', 'python3-matplotlib'):
        "the repository's figures (scripts/flexlink plot, sweep, shaper --plot) draw with it",
}


def package(name: str) -> Package:
    return parse_package(str(SRC / name / 'package.xml'))


def imports(path: Path) -> set[str]:
    """Return the top-level names of the absolute imports in `path`."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names


@cache
def is_ros_package(name: str) -> bool:
    try:
        get_package_prefix(name)
    except (PackageNotFoundError, ValueError):
        return False
    return True


def needed_keys(name: str, files: list[Path]) -> dict[str, set[str]]:
    """Return rosdep key -> the files needing it, for the imports of `files` of package `name`.

    An import that is neither the standard library, nor in `THIRD_PARTY`, nor a ROS package
    fails the test: it needs a row in `THIRD_PARTY` and a key in package.xml.
    """
    needed: dict[str, set[str]] = {}
    for path in files:
        shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        for module in imports(path) - BUILD_TYPE_PROVIDES - {name}:
            if module in sys.stdlib_module_names or module in NEWER_STDLIB:
                continue
            key = THIRD_PARTY.get(module)
            if key is None:
                assert is_ros_package(module), (
                    f'{shown} imports {module!r}, neither a ROS package nor '
                    f'in THIRD_PARTY: add its rosdep key there and to {name}/package.xml')
                key = module
            needed.setdefault(key, set()).add(str(shown))
    return needed


def python_files(name: str, *, tests: bool) -> list[Path]:
    root = SRC / name
    if tests:
        return sorted((root / 'test').glob('**/*.py'))
    return sorted((root / name).glob('**/*.py'))


def names(dependencies) -> set[str]:
    return {d.name for d in dependencies}


def exec_keys(pkg: Package) -> set[str]:
    return names(pkg.exec_depends)  # catkin_pkg puts <depend> into exec_depends too


def test_every_package_is_found() -> None:
    assert PACKAGES == ['flexlink_common', 'flexlink_msgs', 'flexlink_shaper', 'flexlink_sim',
                        'flexlink_tools']


def test_license_file_is_the_apache_2_0_text_the_packages_declare() -> None:
    text = (ROOT / 'LICENSE').read_text()
    assert text.split()[:4] == ['Apache', 'License', 'Version', '2.0,']
    assert 'TERMS AND CONDITIONS FOR USE, REPRODUCTION, AND DISTRIBUTION' in text
    assert 'END OF TERMS AND CONDITIONS' in text
    assert '9. Accepting Warranty or Additional Liability.' in text  # the last section
    for name in PACKAGES:
        assert package(name).licenses == [LICENSE_ID], name
        setup = SRC / name / 'setup.py'
        if setup.exists():
            call = next(node for node in ast.walk(ast.parse(setup.read_text()))
                        if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'setup')
            license_arg = next(k.value for k in call.keywords if k.arg == 'license')
            assert ast.literal_eval(license_arg) == LICENSE_ID, name


@pytest.mark.parametrize('name', PACKAGES)
def test_package_xml_is_valid_and_versions_agree(name: str) -> None:
    pkg = package(name)
    pkg.validate()  # raises InvalidPackage with the reason
    assert pkg.name == name
    setup = SRC / name / 'setup.py'
    if setup.exists():
        assert f"version='{pkg.version}'" in setup.read_text()


@pytest.mark.parametrize('name', PACKAGES)
def test_every_import_of_the_modules_is_an_exec_dependency(name: str) -> None:
    needed = needed_keys(name, python_files(name, tests=False))
    missing = {key: sorted(files) for key, files in needed.items()
               if key not in exec_keys(package(name))}
    assert not missing, f'{name}/package.xml lacks <exec_depend> for {missing}'


@pytest.mark.parametrize('name', PACKAGES)
def test_every_import_of_the_tests_is_a_dependency(name: str) -> None:
    pkg = package(name)
    needed = needed_keys(name, python_files(name, tests=True))
    missing = {key: sorted(files) for key, files in needed.items()
               if key not in exec_keys(pkg) | names(pkg.test_depends)}
    assert not missing, f'{name}/package.xml lacks <test_depend> for {missing}'


@pytest.mark.parametrize('name', PACKAGES)
def test_every_declared_dependency_is_used(name: str) -> None:
    pkg = package(name)
    imported = set(needed_keys(name, python_files(name, tests=False)))
    tested = set(needed_keys(name, python_files(name, tests=True)))
    unused = sorted(k for k in exec_keys(pkg) - imported
                    if (name, k) not in DECLARED_WITHOUT_IMPORT)
    assert not unused, f'{name}: <exec_depend> nothing imports: {unused}'
    unused = sorted(k for k in names(pkg.test_depends) - tested
                    if (name, k) not in DECLARED_WITHOUT_IMPORT)
    assert not unused, f'{name}: <test_depend> nothing in test/ imports: {unused}'


def test_a_new_import_without_its_dependency_is_caught(tmp_path: Path) -> None:
    module = tmp_path / 'new.py'
    module.write_text('import json\nfrom rosbags.highlevel import AnyReader\n'
                      'from . import sibling\n\n\ndef f():\n    import mcap_ros2.decoder\n')
    assert needed_keys('flexlink_shaper', [module]) == {
        'python3-rosbags-pip': {str(module)}, 'mcap-ros2-support': {str(module)}}
    assert not {'python3-rosbags-pip', 'mcap-ros2-support'} <= exec_keys(
        package('flexlink_shaper'))
    module.write_text('import not_a_package_anywhere\n')
    with pytest.raises(AssertionError, match=r'not_a_package_anywhere.*THIRD_PARTY'):
        needed_keys('flexlink_shaper', [module])
