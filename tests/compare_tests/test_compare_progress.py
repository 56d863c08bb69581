"""compare._progress: rate-limited stderr lines, silenced on request."""

from compare._progress import Progress


def test_rate_limit_and_quiet(capsys):
    p = Progress("job", interval=3600)
    p.say("hidden")
    p.say("shown", force=True)
    Progress("quiet", enabled=False).say("x", force=True)
    err = capsys.readouterr().err
    assert "hidden" not in err and "job: shown" in err and "quiet" not in err
    p0 = Progress("fast", interval=0.0)
    p0.say("a")
    p0.say("b")
    assert capsys.readouterr().err.count("fast:") == 2
