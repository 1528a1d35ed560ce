"""One name for the recordings directory (issue 23.12): `uvms sessions|export --recordings-dir`
as `uvms serve --recordings-dir`, the old `--dir` kept as an alias."""

from __future__ import annotations

from backend.recording.writer import Recorder
from cli.main import main


def test_sessions_and_export_take_recordings_dir_and_the_old_dir(tmp_path, capsys):
    root = tmp_path / "rec"
    rec = Recorder(root)
    rec.start_session(name="named-run")
    rec.close()
    outs = []
    for flag in ("--recordings-dir", "--dir"):
        assert main(["sessions", flag, str(root)]) == 0
        # (a viser server of an earlier test in this process may say it stopped meanwhile)
        out = capsys.readouterr().out
        outs.append("".join(x for x in out.splitlines(True) if not x.startswith("(viser)")))
    assert "named-run" in outs[0] and outs[0] == outs[1]
    # export reads that directory under either name: it finds the session (without rows), not
    # "there are no recordings yet" as for a directory it did not get
    answers = []
    for flag in ("--recordings-dir", "--dir"):
        code = main(["export", "latest", flag, str(root), "--format", "csv"])
        answers.append((code, capsys.readouterr().err))
    no_rows = (2, "uvms export: range: no recorded rows in the selection\n")
    assert answers[0] == answers[1] == no_rows
