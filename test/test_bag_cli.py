"""`suspension-sil bag info` and `bag recover` on a recorded run, on cut and damaged copies of it,
and on files that are not bags; every command that reads a bag on a split rosbag2 bag folder.

The recording is conftest's `recorded` run (1 s, `suspension-sil run --composed`, shared by the
tests of recorded bags), or for the split folder the committed support.SMALL_RUN; the commands
run in-process through `cli.main` (one real subprocess checks the exit status and the one-line
error).
"""

import json
import shutil
import struct
import subprocess
import sys
from importlib.metadata import version

import pytest

pytest.importorskip("rclpy")


from support import SMALL_RUN, copy_bag, recover_with_cli, topic_counts  # noqa: E402
from suspension_ros import topics as T  # noqa: E402
from suspension_sil.cli import main as cli  # noqa: E402


def _info(capsys, *args):
    code = cli(["bag", "info", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _one_line_error(code, out, err, *words):
    assert code != 0
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], lines[0]


def test_info_lists_topics_types_counts_rates_duration(recorded, capsys):
    code, out, err = _info(capsys, recorded["bag"])
    assert code == 0, err
    assert "TRUNCATED" not in out
    assert cli(["bag", "info", "--json", str(recorded["bag"])]) == 0
    info = json.loads(capsys.readouterr().out)
    n = int(round(recorded["report"]["duration_s"] * 1000)) + 1
    table = T.topics(recorded["report"]["nodes"])
    for t in table:
        count = recorded["report"]["topics"][t.name]["recorded"]
        times = info["topics"][t.name]
        if t.per_tick:
            assert count == n and times["last_ns"] > times["first_ns"], t.name
        line = next(x for x in out.splitlines() if f"Topic: {t.name} |" in x)
        assert f"| Type: {t.type} |" in line and f"| Count: {count} |" in line, line
        # a rate needs two messages at two times (a status topic's may all carry the last tick's stamp)
        has_rate = count >= 2 and times["last_ns"] > times["first_ns"]
        assert (" Hz |" if has_rate else " - |") in line.split("Rate:")[1], line
    assert len([x for x in out.splitlines() if "Topic: " in x]) == len(table)
    # rates and duration as the --json summary has them
    assert info["complete"] and info["message_count"] == sum(t["count"] for t in info["topics"].values())
    clock = info["topics"]["/clock"]
    assert clock["rate_hz"] == pytest.approx((clock["count"] - 1) / ((clock["last_ns"] - clock["first_ns"]) * 1e-9))
    assert f"Rate: {clock['rate_hz']:.2f} Hz" in out
    assert info["duration_ns"] == info["end_ns"] - info["start_ns"] > 0
    assert f"Duration:          {info['duration_ns'] / 1e9:.9f}s" in out
    assert f"Messages:          {info['message_count']}" in out


def test_info_shows_the_stored_metadata(recorded, capsys):
    code, out, _ = _info(capsys, recorded["bag"])
    assert code == 0
    meta = {}
    for line in out.splitlines():
        if "suspension_sil: " in line:
            key, _, value = line.split("suspension_sil: ", 1)[1].partition(" = ")
            meta[key] = value
    assert meta["seed"] == "1"
    assert meta["version"] == version("suspension-sil")
    assert meta["command_line"].startswith("suspension-sil run --composed --duration 1.0")
    assert meta["controller"] == "sliding" and meta["mode"] == "lockstep"
    assert "ROS Distro:        jazzy" in out
    # the text shows the whole parameter set, indented under its key, as --json stores it
    assert cli(["bag", "info", "--json", str(recorded["bag"])]) == 0
    stored = json.loads(capsys.readouterr().out)["metadata"]["suspension_sil"]["parameters"]
    assert "suspension_sil: parameters =\n" in out
    assert "ros__parameters" in stored and "control_rate_hz: 1000" in stored
    shown = out.split("suspension_sil: parameters =\n", 1)[1].splitlines()
    assert [line.strip() for line in shown[:len(stored.splitlines())]] == [line.strip() for line in stored.splitlines()]


def test_info_on_a_cut_bag_says_truncated_and_hints_recover(recorded, capsys, tmp_path):
    data = recorded["bag"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:len(data) * 6 // 10])
    code, out, _ = _info(capsys, cut)
    assert code == 0
    assert "TRUNCATED" in out and f"suspension-sil bag recover {cut}" in out
    counts = topic_counts(cut, allow_truncated=True)
    assert 0 < counts["/clock"] < recorded["report"]["topics"]["/clock"]["recorded"]
    assert f"Topic: /clock | Type: rosgraph_msgs/msg/Clock | Count: {counts['/clock']} |" in out
    assert "suspension_sil: seed = 1" in out  # written when the file opened
    # recover: complete, indexed, the same messages
    assert recover_with_cli(cut, capsys) == counts
    code, out, _ = _info(capsys, tmp_path / "cut.recovered.mcap")
    assert code == 0 and "TRUNCATED" not in out


def test_info_on_a_bag_cut_before_its_first_chunk(recorded, capsys, tmp_path):
    for size in (0, 8):  # killed before anything reached disk; only the magic
        cut = tmp_path / f"cut{size}.mcap"
        cut.write_bytes(recorded["bag"].read_bytes()[:size])
        code, out, _ = _info(capsys, cut)
        assert code == 0
        assert "Messages:          0" in out and "TRUNCATED" in out and "bag recover" in out


def test_info_on_a_missing_file_is_one_line_and_fails(tmp_path):
    missing = tmp_path / "nothing.mcap"
    proc = subprocess.run([sys.executable, "-m", "suspension_sil", "bag", "info", str(missing)],
                          capture_output=True, text=True, timeout=60)
    _one_line_error(proc.returncode, proc.stdout, proc.stderr, "not found", str(missing))


def test_info_on_files_that_are_not_bags(recorded, capsys, tmp_path):
    _one_line_error(*_info(capsys, recorded["out"] / "params.yaml"), "not an MCAP file")
    _one_line_error(*_info(capsys, recorded["out"] / "report.png"), "not an MCAP file")
    _one_line_error(*_info(capsys, tmp_path / "nothing.mcap"), "not found")
    empty = tmp_path / "empty_folder"
    empty.mkdir()
    _one_line_error(*_info(capsys, empty), "directory without .mcap files")


def test_info_on_a_bag_folder_reads_its_one_file(recorded, capsys):
    code, out, _ = _info(capsys, recorded["out"])  # a folder, as rosbag2 lays a bag out
    assert code == 0 and "Files:             run.mcap" in out


def test_info_on_a_damaged_summary_is_one_line_and_hints_recover(recorded, capsys, tmp_path):
    data = bytearray(recorded["bag"].read_bytes())
    footer = len(data) - 8 - 29  # opcode, length, summary start, summary offset start, crc; then the magic
    summary_start = struct.unpack_from("<Q", data, footer + 9)[0]
    struct.pack_into("<Q", data, footer + 9, summary_start + 7)
    bad = tmp_path / "damaged.mcap"
    bad.write_bytes(bytes(data))
    _one_line_error(*_info(capsys, bad), "damaged", f"suspension-sil bag recover {bad}")
    assert cli(["bag", "recover", str(bad)]) == 0  # the records themselves are intact
    capsys.readouterr()
    assert topic_counts(tmp_path / "damaged.recovered.mcap") == topic_counts(recorded["bag"])


def test_recover_errors_are_one_line(recorded, capsys, tmp_path):
    for path, words in ((tmp_path / "nothing.mcap", ("not found",)),
                        (recorded["out"] / "params.yaml", ("not an MCAP file",))):
        code = cli(["bag", "recover", str(path)])
        captured = capsys.readouterr()
        _one_line_error(code, captured.out, captured.err, *words)
    copy = tmp_path / "run.mcap"
    shutil.copy(recorded["bag"], copy)
    code = cli(["bag", "recover", str(copy), "--out", str(copy)])
    captured = capsys.readouterr()
    _one_line_error(code, captured.out, captured.err, f"{copy} is the input")
    assert topic_counts(copy) == topic_counts(recorded["bag"])  # the source is untouched


def test_every_reader_takes_a_split_bag_folder_as_its_files_together(tmp_path, capsys):
    """A rosbag2 folder of two files cut at the middle /clock (metadata.yaml listing them) reads as
    the one file did: `bag info` (both files named), `--verify`, `report`, `regress`, `replay`'s
    playlist; `bag recover`, which writes one file of one, refuses it in a line naming its files."""
    import yaml

    from suspension_bag import read_raw
    from suspension_ros.playback import Selection, load_playlist
    folder = tmp_path / "split"
    folder.mkdir()
    times = sorted(m.log_time_ns for m in read_raw(SMALL_RUN, ["/clock"]))
    copy_bag(SMALL_RUN, folder / "run_0.mcap", keep=lambda m: m.log_time_ns < times[len(times) // 2])
    copy_bag(SMALL_RUN, folder / "run_1.mcap", keep=lambda m: m.log_time_ns >= times[len(times) // 2])
    (folder / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "relative_file_paths": ["run_0.mcap", "run_1.mcap"]}}))

    def json_of(*args):
        code = cli([*map(str, args), "--json"])
        captured = capsys.readouterr()
        assert code == 0, captured.err
        return json.loads(captured.out)

    split, whole = json_of("bag", "info", "--verify", folder), json_of("bag", "info", "--verify", SMALL_RUN)
    assert [f["path"] for f in split["files"]] == [str(folder / "run_0.mcap"), str(folder / "run_1.mcap")]
    parts = [sum(topic_counts(f["path"]).values()) for f in split["files"]]
    assert min(parts) > 0 and sum(parts) == 1497
    assert split["topics"] == whole["topics"] and split["message_count"] == whole["message_count"] == 1497
    assert split["verified"]["messages"] == 1497
    code, out, _ = _info(capsys, folder)
    assert code == 0 and "Files:             run_0.mcap\n                   run_1.mcap\n" in out
    assert json_of("report", folder, "--out", tmp_path / "a") == json_of("report", SMALL_RUN, "--out", tmp_path / "b")
    regressed, again = json_of("regress", folder), json_of("regress", SMALL_RUN)
    assert regressed.pop("bag") == str(folder) and again.pop("bag") == str(SMALL_RUN)
    assert regressed == again and regressed["passed"]
    played, recorded = load_playlist(folder, Selection()), load_playlist(SMALL_RUN, Selection())
    assert list(played.times) == list(recorded.times) and played.data == recorded.data
    code = cli(["bag", "recover", str(folder)])
    captured = capsys.readouterr()
    _one_line_error(code, captured.out, captured.err, f"{folder} is a split bag of 2 files", "run_0.mcap, run_1.mcap")
