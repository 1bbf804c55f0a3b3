"""The README's Python snippet works as written."""

import re
import subprocess
import sys

from conftest import REPO


def test_the_readme_s_vector_env_snippet_runs_as_written():
    readme = (REPO / "README.md").read_text()
    section = readme.split("## Python: Gymnasium and PettingZoo", 1)[1]
    snippet = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert len(snippet.strip().splitlines()) <= 10, "a ten-line snippet"
    out = subprocess.run([sys.executable, "-c", snippet], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    # 1000 steps of 16 arenas, 10 s episodes: each arena ends at least two.
    outcomes = re.findall(r"^arena (\d+): (\w+)$", out.stdout, re.M)
    assert len(outcomes) >= 32 and {a for a, _ in outcomes} == {str(i) for i in range(16)}, out.stdout
