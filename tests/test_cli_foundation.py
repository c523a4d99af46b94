import subprocess
import sys

from paintnet.cli import main
from tests.helpers.foundation import write_tiny_dataset


def test_inspect_dataset_root_and_category(tmp_path, capsys):
    write_tiny_dataset(tmp_path / "root", n=5)
    assert main(["inspect", str(tmp_path / "root")]) == 0
    out = capsys.readouterr().out
    for needle in (
        "dataset root",
        "train_samples: 4",
        "test_samples: 1",
        "scale_factor_mm",
        "strokes_per_sample_mean: 2",
    ):
        assert needle in out
    sample = tmp_path / "root" / "boxes" / "box_000"
    assert main(["inspect", str(sample)]) == 0
    out = capsys.readouterr().out
    assert (
        "vertices: 8" in out and "faces: 12" in out and "strokes: 2" in out and "bbox_min_mm" in out
    )


def test_inspect_bad_input_exits_nonzero_with_one_line(tmp_path, capsys):
    f = tmp_path / "trajectory.txt"
    f.write_text("X;Y;Z;A;B;C;strokeId\n1;2;3\n")
    assert main(["inspect", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(f) in err and ":2:" in err


def test_python_m_paintnet():
    r = subprocess.run([sys.executable, "-m", "paintnet", "info"], capture_output=True, text=True)
    assert r.returncode == 0 and "paintnet: " in r.stdout


def test_a_reader_that_leaves_the_pipe_early_is_not_a_traceback():
    """`paintnet inspect ... | head`: the write that finds the pipe closed ends the command
    quietly (exit 0), as the shell's own tools do."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import paintnet.cli.info as info\n"
        "from paintnet.cli import main\n"
        "def run(args):\n"
        "    for _ in range(200000):\n"
        "        print('x' * 80)\n"
        "    return 0\n"
        "info.run = run\n"
        "sys.exit(main(['info']))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout is not None and proc.stderr is not None
    assert proc.stdout.read(100)  # what `head` reads, then it leaves
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0, err
    assert "Traceback" not in err and "BrokenPipe" not in err, err
