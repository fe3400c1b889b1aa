"""Bad rosbag2 input: a clear error naming the bag, topic and time (io.E12xx), a non-zero exit of
``python -m f1ope.io rosbag2``, and nothing written under the output name."""
import glob
import os

import numpy as np
import pytest

from test_io_support import MAP, run_module

from f1ope.io import ros_types
from f1ope.io.synthetic import write_synthetic_bag


def _import(bag, out, *extra):
    return run_module("rosbag2", bag, "--map", MAP, "--out", out, *extra)


def _expect_error(tmp_path, bag, error_id, *needles, extra=()):
    out = str(tmp_path / "out")
    p = _import(bag, out, *extra)
    assert p.returncode == (2 if error_id == "io.E1208" else 3), p.stderr + p.stdout
    assert f"[f1ope.{error_id}]" in p.stderr, p.stderr
    for n in needles:
        assert n in p.stderr, (n, p.stderr)
    assert not os.path.exists(out)
    assert not glob.glob(out + ".tmp.*")
    return p.stderr


def _storage_file(bag):
    return [f for f in glob.glob(os.path.join(bag, "*")) if f.endswith((".db3", ".mcap"))][0]


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_corrupt_bag(tmp_path, storage):
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, storage, steps=40)
    f = _storage_file(bag)
    data = bytearray(open(f, "rb").read())
    data[: len(data) // 2] = os.urandom(len(data) // 2)
    open(f, "wb").write(bytes(data))
    _expect_error(tmp_path, bag, "io.E1201", f"bag {bag}")


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_truncated_bag(tmp_path, storage):
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, storage, steps=40)
    f = _storage_file(bag)
    size = os.path.getsize(f)
    with open(f, "r+b") as fh:
        fh.truncate(size // 3)
    _expect_error(tmp_path, bag, "io.E1201", f"bag {bag}")


def test_missing_topic(tmp_path):
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, steps=40)
    cfg = tmp_path / "import.yaml"
    cfg.write_text("topics:\n  scan: /laser/scan\n")
    _expect_error(tmp_path, bag, "io.E1202", f"bag {bag}", "/laser/scan", "/scan", extra=("--config", str(cfg)))


def test_non_monotonic_stamps(tmp_path):
    bag = str(tmp_path / "bag")
    t = 50.13 + 0.05 * np.arange(40)
    t[20] = t[18] - 0.01  # one command stamped before its predecessor
    write_synthetic_bag(bag, MAP, steps=40, cmd_times=t)
    _expect_error(tmp_path, bag, "io.E1203", f"bag {bag}", "topic /drive", "non-monotonic", f"t = {t[18] - 0.01:.9f}"[:12])


def test_duplicated_stamps(tmp_path):
    bag = str(tmp_path / "bag")
    t = 50.13 + 0.05 * np.arange(40)
    t[11] = t[10]
    write_synthetic_bag(bag, MAP, steps=40, cmd_times=t)
    _expect_error(tmp_path, bag, "io.E1204", f"bag {bag}", "topic /drive", "duplicated", f"t = {t[10]:.9f}"[:12])


def test_unknown_message_type(tmp_path):
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, steps=40, drive_type=ros_types.STRING)
    _expect_error(tmp_path, bag, "io.E1205", f"bag {bag}", "topic /drive", "std_msgs/msg/String",
                  "ackermann_msgs/msg/AckermannDriveStamped")


def test_scan_with_another_beam_count(tmp_path):
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, steps=40, odd_beams_at=17)
    err = _expect_error(tmp_path, bag, "io.E1206", f"bag {bag}", "topic /scan", "1080 beams", "expected 1081", "t = ")
    assert "t = 50." in err


def test_commands_without_a_pose_before_them(tmp_path):
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, steps=40, pose_from_s=0.5)
    _expect_error(tmp_path, bag, "io.E1207", f"bag {bag}", "topic /drive", "no pose message (/pf/pose/odom)",
                  "t = 50.1")


def test_unknown_config_key_names_the_nearest(tmp_path):
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, steps=40)
    cfg = tmp_path / "import.yaml"
    cfg.write_text("topics:\n  scna: /scan\n")
    _expect_error(tmp_path, bag, "io.E1208", "unknown key 'scna'", "did you mean 'scan'", extra=("--config", str(cfg)))


def test_existing_output_is_kept(tmp_path):
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, steps=40)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    p = _import(bag, str(out))
    assert p.returncode == 3 and "[f1ope.io.E1209]" in p.stderr
    assert (out / "keep.txt").read_text() == "x"


def test_console_script_entry_point(tmp_path):
    """`f1ope-import` (installed with the package) is the same command as python -m f1ope.io."""
    import shutil
    import subprocess
    exe = shutil.which("f1ope-import")
    if exe is None:
        pytest.skip("f1ope-import is not installed (pip install ./python)")
    bag = str(tmp_path / "bag")
    write_synthetic_bag(bag, MAP, steps=40)
    p = subprocess.run([exe, "rosbag2", bag, "--map", MAP, "--out", str(tmp_path / "out")], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    assert os.path.exists(str(tmp_path / "out" / "train.h5"))
    p = subprocess.run([exe, "rosbag2", bag, "--map", MAP, "--out", str(tmp_path / "out")], capture_output=True,
                       text=True)
    assert p.returncode == 3 and "[f1ope.io.E1209]" in p.stderr
