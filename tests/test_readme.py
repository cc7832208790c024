"""The README's two commands are the ones CI and a new user run."""
import os
import re

from tests.conftest import ROOT


def _readme():
    return open(os.path.join(ROOT, "README.md")).read()


def test_ci_runs_the_readme_test_command():
    ci = open(os.path.join(ROOT, ".ci", "run")).read()
    block = re.search(r"## Run the tests\s+```(?:bash|sh)?\n(.*?)```", _readme(), re.S)
    assert block, "README needs a '## Run the tests' section with a code block"
    for line in block.group(1).strip().splitlines():
        for part in line.split("&&"):
            assert part.strip() in ci, part


def test_readme_scene_command_names_existing_files():
    block = re.search(r"## Set up and run a scene\s+```(?:bash|sh)?\n(.*?)```", _readme(), re.S)
    assert block
    for path in re.findall(r"(scenes/\w+\.py)", block.group(1)):
        assert os.path.exists(os.path.join(ROOT, path)), path
