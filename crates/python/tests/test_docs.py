"""The Python blocks of the README and the docs, run as written.

The tutorial's (docs/tutorial.md, step 5) runs in a scratch folder holding the files its RON blocks
write (`// file: PATH`), after the steps before it; the README's and docs/python.md's run as they
are. A block that raises fails the test.
"""
import contextlib
import io
import os
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


def blocks(text, lang):
    return re.findall(r"^```" + lang + r"\n(.*?)^```", text, flags=re.S | re.M)


def run_block(code):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "<doc block>", "exec"), {"__name__": "__doc_block__"})
    return out.getvalue()


@pytest.mark.parametrize("page", ["README.md", "docs/python.md"])
def test_the_python_blocks_of_a_page_run(page):
    text = (ROOT / page).read_text(encoding="utf-8")
    found = blocks(text, "python")
    assert found, f"{page} has no Python block"
    for code in found:
        printed = run_block(code)
        # The paper's case: 205 s, and a path error that stays small after the transient.
        t_end, err = (float(x) for x in printed.split())
        assert abs(t_end - 204.9) < 0.2 and err < 1e-2, printed


def test_the_tutorial_runs_as_written(tmp_path):
    text = (ROOT / "docs/tutorial.md").read_text(encoding="utf-8")
    files = 0
    for body in blocks(text, "ron"):
        first = body.splitlines()[0]
        assert first.startswith("// file: "), first
        path = tmp_path / first[len("// file: "):].strip()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(body, encoding="utf-8")
        files += 1
    assert files == 3
    code = blocks(text, "python")
    assert len(code) == 1
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        printed = run_block(code[0]).split()
    finally:
        os.chdir(cwd)
    # m + X_u̇ = 20 + 8 kg, as the page's comment says; the scenario flies its 40 s to the end.
    assert float(printed[0]) == 28.0
    assert abs(float(printed[1]) - 39.9) < 0.2, printed
    assert float(printed[2]) < 0.1, printed
