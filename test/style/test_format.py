"""The C++ style check as a test: every tracked C++ file is what clang-format makes of it."""
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def tracked_cpp_files():
    out = subprocess.run(["git", "ls-files", "*.cpp", "*.h", "*.hpp", "*.cc"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if line]


def test_there_are_cpp_files_to_check():
    assert len(tracked_cpp_files()) > 100


def test_every_cpp_file_is_formatted():
    result = subprocess.run([str(ROOT / "test/style/check_format.sh")], cwd=ROOT, capture_output=True, text=True)
    if result.returncode == 3:  # another clang-format than the one the tree is formatted with
        pytest.skip(result.stdout.strip())
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_check_sees_a_badly_formatted_file(tmp_path):
    # The check must fail on a file clang-format would change (here: an indentation of 5 spaces).
    source = tmp_path / "bad.cpp"
    source.write_text("int f() {\n     return 1;\n}\n")
    (tmp_path / ".clang-format").write_text((ROOT / ".clang-format").read_text())
    result = subprocess.run(["clang-format", "--dry-run", "--Werror", str(source)], capture_output=True, text=True)
    assert result.returncode != 0
