"""The README's "From Python" example runs as written (from the repository's root)."""

import os
import re

from conftest import REPO


def test_the_readme_example_runs():
    text = (REPO / "README.md").read_text()
    code = re.search(r"## From Python.*?```python\n(.*?)```", text, re.S).group(1)
    here = os.getcwd()
    os.chdir(REPO)
    try:
        env = {}
        exec(compile(code, "README.md", "exec"), env)
    finally:
        os.chdir(here)
    assert env["image"].shape == (48, 64, 3)
    assert env["passes"]["irradiance"].shape == (48, 64, 1)
    assert env["rows"]["irradiance"][0, 0] > 0
    assert env["table"]["method"][0] == "analytic"
