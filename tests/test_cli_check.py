"""``tankpilot check`` and ``tankpilot keygen`` as a user runs them (a real subprocess)."""

from __future__ import annotations

import hashlib
import io
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from shared.config.builtin import resolve_model_path
from shared.protocol.signing import load_key
from shore.cli.main import main as cli_main


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "shore.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_check_builtin_model_and_tank() -> None:
    r = _run("check", "--model", "kvlcc2", "--tank", "etsin-upm")
    assert r.returncode == 0, r.stderr
    assert "model kvlcc2: ok" in r.stdout
    assert "fits tank etsin-upm" in r.stdout


def test_equal_sonar_angles_with_the_paper_estimator_are_warned_of(tmp_path: Path) -> None:
    text = resolve_model_path("trawler").read_text(encoding="utf-8")
    assert text.count("gamma_deg = ") == 2 and 'kind = "fused"' in text
    lines = [
        "gamma_deg = 15.0" if ln.strip().startswith("gamma_deg = ") else ln
        for ln in text.splitlines()
    ]
    text = "\n".join(lines).replace('kind = "fused"', 'kind = "paper"', 1)
    f = tmp_path / "equal.toml"
    f.write_text(text, encoding="utf-8")
    r = _run("check", "--model", str(f), "--tank", "etsin-upm")
    assert r.returncode == 0, r.stderr  # it can run: a warning, not a refusal
    assert "warning:" in r.stdout and "arming will be refused" in r.stdout, r.stdout
    r = _run("check", "--model", "trawler", "--tank", "etsin-upm")
    assert "warning" not in r.stdout


def test_bad_file_one_message_no_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        resolve_model_path("kvlcc2").read_text().replace("mass_kg = 3351.75", "mass_kg = -5")
    )
    r = _run("check", "--model", str(bad))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert f"{bad}: hull.mass_kg = -5: must be > 0" in r.stderr


def test_run_file_checked_against_model_and_tank(tmp_path: Path) -> None:
    run = tmp_path / "run.toml"
    run.write_text("speed_mps = 9.0\nstart_x_m = 5.0\nend_x_m = 90.0\n")
    r = _run("check", "--model", "kvlcc2", "--tank", "etsin-upm", "--run", str(run))
    assert r.returncode == 2
    assert "speed_mps = 9.0: faster than model 'kvlcc2' accepts" in r.stderr


def test_keygen_writes_a_loadable_key(tmp_path: Path) -> None:
    path = tmp_path / "boat.key"
    r = _run("keygen", str(path))
    assert r.returncode == 0, r.stderr
    assert len(bytes.fromhex(path.read_text().strip())) == 32
    again = _run("keygen", str(path))
    assert again.returncode == 2 and "refusing to overwrite" in again.stderr


# MAVProxy's signing key for this passphrase, worked out independently of tankpilot:
# the SHA-256 of its ASCII bytes (MAVProxy's signing module, passphrase_to_key)
PASSPHRASE = "tow-tank-7 orange lathe quartz"


def test_keygen_from_a_passphrase_on_stdin_is_its_sha256(tmp_path: Path) -> None:
    path = tmp_path / "boat.key"
    r = _run_input(PASSPHRASE + "\n", "keygen", "--passphrase-stdin", str(path))
    assert r.returncode == 0, r.stderr
    assert path.read_text() == hashlib.sha256(PASSPHRASE.encode("ascii")).hexdigest() + "\n"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_key(path) == hashlib.sha256(PASSPHRASE.encode("ascii")).digest()
    assert PASSPHRASE not in r.stdout + r.stderr  # never echoed
    assert "warning" not in r.stderr  # 30 characters: long enough
    # the file is kept unless --force, and is narrowed to 0600 when overwritten
    again = _run_input("other\n", "keygen", "--passphrase-stdin", str(path))
    assert again.returncode == 2 and "refusing to overwrite" in again.stderr
    path.chmod(0o644)
    forced = _run_input("short one\n", "keygen", "--passphrase-stdin", "--force", str(path))
    assert forced.returncode == 0, forced.stderr
    assert bytes.fromhex(path.read_text()) == hashlib.sha256(b"short one").digest()
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert "warning: the passphrase is 9 characters" in forced.stderr


def test_keygen_refuses_a_passphrase_mavproxy_could_not_type(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """In-process (the CLI's main), one refusal per rule: what is wrong is named."""
    path = tmp_path / "boat.key"
    for text, says in [
        ("\n", "the passphrase is empty"),
        ("Schiffsmodell-Prüfung\n", "'ü'"),
        ('say "hello" twice over\n', "'\"'"),
        (" leading space and more text\n", "begins or ends with a space"),
        ("tab\there and then some more\n", "'\\t'"),
    ]:
        monkeypatch.setattr(sys, "stdin", io.StringIO(text))
        assert cli_main(["keygen", "--passphrase-stdin", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("tankpilot: ") and err.count("\n") == 1, err
        assert says in err, (text, err)
        assert not path.exists()


def _run_input(stdin: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "shore.cli.main", *args],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
