"""The C++ core installs as a CMake package that another project finds and links."""

import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_find_package_legofn_links(tmp_path):
    build = ROOT / "build" / "py"
    prefix = tmp_path / "prefix"
    subprocess.run(
        ["cmake", "--install", str(build), "--component", "core", "--prefix", str(prefix)],
        check=True,
        capture_output=True,
    )
    assert (prefix / "lib" / "cmake" / "legofn" / "legofnConfig.cmake").exists()
    consumer = tmp_path / "consumer"
    shutil.copytree(ROOT / "cpp" / "tests" / "consumer", consumer)
    subprocess.run(
        ["cmake", "-S", str(consumer), "-B", str(consumer / "b"), f"-DCMAKE_PREFIX_PATH={prefix}"],
        check=True,
        capture_output=True,
    )
    subprocess.run(["cmake", "--build", str(consumer / "b")], check=True, capture_output=True)
    out = subprocess.run([str(consumer / "b" / "consumer")], check=True, capture_output=True)
    assert out.stdout.decode().strip() == "0.1.0"
