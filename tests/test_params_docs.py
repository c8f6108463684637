"""The parameter YAML files and README tables are rendered from the nodes' PARAMS tables."""

import subprocess
import sys
from pathlib import Path

import yaml
from flexlink_shaper.config import PARAMS as SHAPER_PARAMS
from flexlink_sim.config import PARAMS as SIM_PARAMS
from flexlink_tools.generator_config import PARAMS as GENERATOR_PARAMS
from flexlink_tools.identifier_config import PARAMS as IDENTIFIER_PARAMS
from flexlink_tools.recorder_config import PARAMS as RECORDER_PARAMS
from flexlink_tools.replay_config import PARAMS as REPLAY_PARAMS

ROOT = Path(__file__).resolve().parents[1]


def test_rendered_files_are_up_to_date() -> None:
    out = subprocess.run([sys.executable, str(ROOT / 'scripts' / 'render_params.py'), '--check'],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr


def test_yaml_defaults_equal_the_tables() -> None:
    for node, package, table in (('sim_node', 'flexlink_sim', SIM_PARAMS),
                                 ('shaper_node', 'flexlink_shaper', SHAPER_PARAMS),
                                 ('command_generator', 'flexlink_tools', GENERATOR_PARAMS),
                                 ('recorder', 'flexlink_tools', RECORDER_PARAMS),
                                 ('replay', 'flexlink_tools', REPLAY_PARAMS),
                                 ('identifier_node', 'flexlink_tools', IDENTIFIER_PARAMS)):
        path = ROOT / 'ros2_ws' / 'src' / package / 'config' / f'{node}.yaml'
        values = yaml.safe_load(path.read_text())['/**']['ros__parameters']
        # a node with live parameters: its file loads live (ros2 param load), so a read-only
        # parameter at its default is only a comment
        live = any(not spec.read_only for spec in table)
        written = [spec for spec in table if not (live and spec.read_only)]
        assert set(values) == {spec.name for spec in written}
        for spec in written:
            want = list(spec.default) if isinstance(spec.default, tuple) else spec.default
            assert values[spec.name] == want, spec.name
            assert type(values[spec.name]) is type(want), spec.name
