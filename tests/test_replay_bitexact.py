"""Record a live run, replay it from the recording alone: the timeline is identical, byte for
byte."""

from sim.cli import main


def test_replay_reproduces_live_timeline(tmp_path):
    live, again = tmp_path / "live", tmp_path / "replay"
    rec = tmp_path / "run.fits"
    assert main(["run", "short_consistency", "--days", "3", "--seed", "5", "--out", str(live),
                 "--record", str(rec), "--no-plots", "--quiet"]) == 0
    assert main(["replay", str(rec), "--out", str(again), "--quiet"]) == 0
    a = (live / "timeline.csv").read_bytes()
    b = (again / "timeline.csv").read_bytes()
    assert len(a.splitlines()) > 100
    assert a == b


def test_replay_of_a_different_seed_differs(tmp_path):
    """Guard against a replay that ignores the recording: another seed's timeline differs."""
    r1, r2 = tmp_path / "a.fits", tmp_path / "b.fits"
    for seed, rec in ((5, r1), (6, r2)):
        assert main(["run", "short_consistency", "--days", "1", "--seed", str(seed),
                     "--out", str(tmp_path / f"o{seed}"), "--record", str(rec), "--no-plots",
                     "--quiet"]) == 0
    assert main(["replay", str(r2), "--out", str(tmp_path / "rb"), "--quiet"]) == 0
    assert ((tmp_path / "rb" / "timeline.csv").read_bytes()
            != (tmp_path / "o5" / "timeline.csv").read_bytes())


def test_replay_with_ground_templates_uses_the_recorded_templates(tmp_path):
    """With [truth] template_counts the templates travel in the recorded load document: the
    replay's timeline is the live one byte for byte, and differs from the generating-profile
    run of the same seed (the templates reached the TOA estimator)."""
    scn = tmp_path / "tpl.toml"
    scn.write_text('[scenario]\nextends = "short_consistency"\n[truth]\ntemplate_counts = 20000\n')
    rec = tmp_path / "run.fits"
    assert main(["run", str(scn), "--days", "2", "--seed", "5", "--out", str(tmp_path / "live"),
                 "--record", str(rec), "--no-plots", "--quiet"]) == 0
    assert main(["replay", str(rec), "--out", str(tmp_path / "again"), "--quiet"]) == 0
    assert main(["run", "short_consistency", "--days", "2", "--seed", "5", "--out",
                 str(tmp_path / "profile"), "--no-plots", "--quiet"]) == 0
    live, again, profile = ((tmp_path / d / "timeline.csv").read_bytes()
                            for d in ("live", "again", "profile"))
    assert live == again
    assert live != profile
