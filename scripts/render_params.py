"""Render each node's parameter table into its config YAML and the README (one source).

``scripts/flexlink render-params`` rewrites ``ros2_ws/src/<pkg>/config/<node>.yaml`` and the
README section between ``<!-- params:<node> -->`` markers from the node's ``PARAMS`` table;
``--check`` only reports files that are out of date (tests/test_params_docs.py runs it).
"""

import argparse
import re
import sys
from pathlib import Path

from flexlink_common.param_table import ParamSpec, markdown_table, to_yaml
from flexlink_shaper import config as shaper_config
from flexlink_shaper import trajectory_config
from flexlink_sim import config as sim_config
from flexlink_tools import generator_config, identifier_config, recorder_config, replay_config

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / 'ros2_ws' / 'src'
README = ROOT / 'README.md'

#: node name -> (package, parameter table)
NODES: dict[str, tuple[str, tuple[ParamSpec, ...]]] = {
    'sim_node': ('flexlink_sim', sim_config.PARAMS),
    'shaper_node': ('flexlink_shaper', shaper_config.PARAMS),
    'trajectory_shaper_node': ('flexlink_shaper', trajectory_config.PARAMS),
    'command_generator': ('flexlink_tools', generator_config.PARAMS),
    'recorder': ('flexlink_tools', recorder_config.PARAMS),
    'replay': ('flexlink_tools', replay_config.PARAMS),
    'identifier_node': ('flexlink_tools', identifier_config.PARAMS),
}


def yaml_path(node: str) -> Path:
    """Return the path of the node's defaults file in its package's config/ folder."""
    return SRC / NODES[node][0] / 'config' / f'{node}.yaml'


def rendered_readme(text: str) -> str:
    """README text with every node's marked parameter section re-rendered."""
    for node, (_, table) in NODES.items():
        pattern = re.compile(rf'(<!-- params:{node} -->\n).*?(<!-- /params:{node} -->)', re.S)
        found = pattern.search(text)
        if not found:
            msg = f'README.md has no <!-- params:{node} --> section'
            raise SystemExit(msg)
        text = (text[:found.start()] + found.group(1) + markdown_table(table) + found.group(2)
                + text[found.end():])
    return text


def main(argv: list[str] | None = None) -> int:
    """Write (or with --check, only compare) every node's defaults file and README table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='only report stale files')
    args = parser.parse_args(argv)
    wanted = {yaml_path(node): to_yaml(table) for node, (_, table) in NODES.items()}
    wanted[README] = rendered_readme(README.read_text())
    stale = [p for p, text in wanted.items() if not p.exists() or p.read_text() != text]
    if args.check:
        for path in stale:
            print(f'{path.relative_to(ROOT)} is out of date: run scripts/flexlink render-params',
                  file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(wanted[path])
        print(f'wrote {path.relative_to(ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
