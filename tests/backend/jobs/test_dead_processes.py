"""A process that dies (SIGKILL, a segfault) leaves nothing running and nothing stale behind:
its converter child dies with it, its jobs are taken over at the next start-up at once, its
temporary files are removed, and a converter that crashes fails its job with a message.

Every fault here is real: processes are killed with SIGKILL, the converter crashes on a real IFC
file whose IfcLocalPlacement chain is made cyclic.
"""

from __future__ import annotations

import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from campata import vocab
from campata.jobs.isolation import ChildCrashedError, call_in_child
from campata.owners import file_tag, host_digest, owner_alive, owner_token, tag_in_name
from tests.backend.services.helpers import HOUSE_SAMPLE, TEST_PEPPER, settings_for

REPO = Path(__file__).resolve().parents[3]
OFFICE_SAMPLE = "ifc/web-ifc-buildings/Office_A_20110811.ifc"
CAMPATA = Path(sys.executable).parent / "campata"


def _env(data_dir: Path) -> dict[str, str]:
    return {**os.environ, "CAMPATA_DATA_DIR": str(data_dir), "CAMPATA_SECRET_KEY": TEST_PEPPER,
            "PYTHONPATH": str(REPO)}


def _wait_until(condition, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # a zombie not yet reaped by its (new) parent is gone as well
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def cyclic_placement_ifc(shared_data: Path, tmp_path: Path) -> Path:
    """The house sample with its site's IfcLocalPlacement made relative to a storey's placement,
    which is itself (through the building's) relative to the site's: a placement cycle."""
    text = (shared_data / HOUSE_SAMPLE).read_text()
    site = re.search(r"^#(\d+)=IFCLOCALPLACEMENT\(\$,(#\d+)\);", text, re.M)
    assert site, "the sample has a top-level placement"
    child = re.search(rf"^#(\d+)=IFCLOCALPLACEMENT\(#{site.group(1)},#\d+\);", text, re.M)
    grandchild = re.search(rf"^#(\d+)=IFCLOCALPLACEMENT\(#{child.group(1)},#\d+\);", text, re.M)
    assert child and grandchild, "the sample nests placements two deep"
    cyclic = text.replace(site.group(0), f"#{site.group(1)}=IFCLOCALPLACEMENT(#{grandchild.group(1)},{site.group(2)});")
    path = tmp_path / "cyclic-placement.ifc"
    path.write_text(cyclic)
    return path


# ---- the converter child ------------------------------------------------------------------------

def test_a_child_that_segfaults_is_an_error_naming_the_signal_and_its_stage() -> None:
    with pytest.raises(ChildCrashedError) as caught:
        call_in_child("tests.backend.jobs.targets.segfault", {})
    assert caught.value.signal_name == "SIGSEGV" and caught.value.stage == "geometry"
    assert "SIGSEGV: segmentation fault" in str(caught.value) and "'geometry'" in str(caught.value)


def test_the_converter_child_dies_with_its_parent_killed_by_sigkill(tmp_path: Path) -> None:
    pid_file = tmp_path / "child.pid"
    parent = subprocess.Popen(
        [sys.executable, "-c", "import sys; from campata.jobs.isolation import call_in_child; "
         f"call_in_child('tests.backend.jobs.targets.report_pid_then_wait', {{'path': {str(pid_file)!r}}})"],
        cwd=REPO, env=_env(tmp_path / "data"))
    try:
        child = int(_wait_until(lambda: pid_file.exists() and pid_file.read_text(), 60, "the child's pid"))
        assert not _gone(child)
        parent.kill()
        parent.wait()
        _wait_until(lambda: _gone(child), 5, f"the child {child} to die with its parent")
    finally:
        parent.kill()
        parent.wait()


# ---- the CLI and the job of a file that crashes the converter ----------------------------------

def test_import_ifc_of_a_cyclic_placement_fails_its_job_and_exits_1_with_a_message(
        shared_data: Path, tmp_path: Path) -> None:
    data = tmp_path / "data"
    ifc = cyclic_placement_ifc(shared_data, tmp_path)
    r = subprocess.run([str(CAMPATA), "import-ifc", str(ifc), "--scene", "Cycles"], cwd=REPO, env=_env(data),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)  # not 139: the CLI did not crash
    assert "error: parsing cyclic-placement.ifc failed: the IFC converter crashed on this file" in r.stderr
    assert "SIGSEGV: segmentation fault" in r.stderr and "Traceback" not in r.stderr
    db = sqlite3.connect(settings_for(data).index_path)
    try:
        jobs = db.execute("SELECT status, message FROM jobs").fetchall()
        models = db.execute("SELECT status, message FROM models").fetchall()
    finally:
        db.close()
    assert [s for s, _ in jobs] == ["failed"] and "SIGSEGV" in jobs[0][1]
    assert [s for s, _ in models] == ["failed"] and models[0][1] == jobs[0][1]
    assert not list((data / "tmp").glob("job-*")), "the job's temporary folder was removed"


# ---- a platform killed mid-job: the next start takes over at once ------------------------------

def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def test_a_killed_import_leaves_no_converter_and_its_job_is_taken_over_at_the_next_start(
        shared_data: Path, tmp_path: Path) -> None:
    from campata.platform import open_platform

    data = tmp_path / "data"
    # The 3.9 MB office building: its conversion lasts long enough to be caught (the house's ended
    # before the poll saw it, once in a few quiet runs).
    cli = subprocess.Popen([str(CAMPATA), "import-ifc", str(shared_data / OFFICE_SAMPLE), "--scene", "Offices"],
                           cwd=REPO, env=_env(data), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    index_path = settings_for(data).index_path

    def converting() -> list | None:
        if cli.poll() is not None:
            out, err = cli.communicate()
            raise AssertionError(f"campata import-ifc ended (exit {cli.returncode}) before it was seen converting: "
                                 f"{out.decode()[-1000:]} {err.decode()[-2000:]}")
        try:
            db = sqlite3.connect(index_path, timeout=1)
            try:
                row = db.execute("SELECT id FROM jobs WHERE status = 'running' AND stage LIKE 'converting%'").fetchone()
            finally:
                db.close()
        except sqlite3.Error:
            return None
        return row and [row[0], _children(cli.pid)]

    try:
        job_id, children = _wait_until(converting, 120, "the import job to be converting")
    except AssertionError as timed_out:
        jobs = sqlite3.connect(index_path, timeout=5).execute("SELECT status, stage, message FROM jobs").fetchall() \
            if index_path.exists() else "no index yet"
        cli.kill()
        out, err = cli.communicate()
        raise AssertionError(f"{timed_out}; jobs: {jobs}; the CLI wrote: {out.decode()[-1000:]} {err.decode()[-2000:]}") from None
    finally:
        if cli.poll() is None:
            cli.kill()
        cli.wait()
    assert children, "the converter runs in a child process"
    for child in children:
        _wait_until(lambda c=child: _gone(c), 5, f"the converter child {child} to die with the CLI")
    left = list((data / "tmp").glob(f"job-*-p{host_digest()}.{cli.pid}.*"))
    assert left, "the killed job left its temporary folder"
    started = time.monotonic()
    p = open_platform(settings_for(data), start_jobs=True)
    try:
        assert not any(d.exists() for d in left), "start-up removed the dead job's temporary folder"
        job = p.jobs.wait(job_id, timeout_s=120)
        assert job.status == "done" and job.attempts == 2, job
        assert time.monotonic() - started < 60  # taken over at once, not after a heartbeat timeout
    finally:
        p.close()


# ---- temporary files of dead processes ---------------------------------------------------------

WRITER = """
import sys, threading, time
from pathlib import Path
from campata.services.uploads import spool_file
from campata.stores.lake.filesystem import FilesystemLake

class Endless:
    def read(self, n=-1):
        time.sleep(0.02)
        return b"x" * 1024

tmp, lake_root = Path(sys.argv[1]), Path(sys.argv[2])
threading.Thread(target=spool_file, args=(Endless(), tmp, 1 << 40, "big.ifc"), daemon=True).start()
threading.Thread(target=FilesystemLake(lake_root).put, args=("models/big.ifc", Endless()), daemon=True).start()
time.sleep(600)
"""


def test_start_up_removes_the_temporary_files_of_dead_processes_only(tmp_path: Path) -> None:
    from campata.platform import open_platform
    from campata.services.uploads import spool_file

    data = tmp_path / "data"
    settings = settings_for(data)
    tmp_dir, lake_root = data / "tmp", settings.lake_dir
    tmp_dir.mkdir(parents=True)
    writer = subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_dir), str(lake_root)], cwd=REPO,
                              env=_env(data))
    try:
        _wait_until(lambda: list(tmp_dir.glob("upload-*.part")) and list((lake_root / "tmp").glob("put-*")), 30,
                    "the writer's partial files")
    finally:
        writer.kill()
        writer.wait()
    dead = sorted(tmp_dir.glob("upload-*.part")) + sorted((lake_root / "tmp").glob("put-*"))
    assert all(tag_in_name(f.name)[1] == writer.pid for f in dead)
    # a live upload of this very process, a fresh file of an older version, and a file of another
    # container sharing the data directory whose pid means nothing here
    live = spool_file(open(__file__, "rb"), tmp_dir, 1 << 30, "live.ifc")
    untagged = tmp_dir / "upload-oldversion.part"
    untagged.write_bytes(b"x")
    other_host = tmp_dir / f"upload-p{'0' * 8 if host_digest() != '0' * 8 else '1' * 8}.{writer.pid}.1-x.part"
    other_host.write_bytes(b"x")
    p = open_platform(settings, start_jobs=False)
    try:
        assert not any(f.exists() for f in dead)
        assert live.path.exists() and f"-p{file_tag()}-" in live.path.name and untagged.exists()
        assert other_host.exists()
    finally:
        p.close()
        live.discard()


def test_an_owner_token_names_this_process_and_a_dead_one_is_known_dead() -> None:
    assert owner_alive(owner_token()) is True
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    token = owner_token(proc.pid)
    assert owner_alive(token) is True
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert owner_alive(token) is False
    host, pid, start, boot = token.split(":")
    assert owner_alive(f"{host}:{os.getpid()}:{start}:{boot}") is False, "same pid, other start time: another process"
    assert owner_alive(f"elsewhere:{pid}:{start}:{boot}") is None


def test_an_import_ifc_killed_at_random_points_again_and_again_still_ends_with_one_complete_model(
        shared_data: Path, tmp_path: Path) -> None:
    """``campata import-ifc`` SIGKILLed at a random moment of its job (fetching, converting, loading
    the graph, indexing), twice, then run once more: the model is parsed once, completely, and fsck
    finds nothing (the seed is printed; CAMPATA_FAULT_SEED replays it)."""
    import random

    from campata.platform import open_platform
    from campata.services import fsck

    seed = int(os.environ.get("CAMPATA_FAULT_SEED") or random.SystemRandom().randrange(1 << 30))
    print(f"fault seed {seed} (CAMPATA_FAULT_SEED={seed} replays it)")
    rng = random.Random(seed)
    data = tmp_path / "data"
    index_path = settings_for(data).index_path
    command = [str(CAMPATA), "import-ifc", str(shared_data / HOUSE_SAMPLE), "--scene", "Houses"]

    def job_state() -> str | None:
        """'running', 'finished' (a kill came after the job's end), or None while neither."""
        try:
            db = sqlite3.connect(index_path, timeout=1)
            try:
                statuses = {r[0] for r in db.execute("SELECT status FROM jobs")}
            finally:
                db.close()
        except sqlite3.Error:
            return None
        return "running" if "running" in statuses else "finished" if statuses & {"done", "failed"} else None

    stages = []
    for _ in range(2):
        cli = subprocess.Popen(command, cwd=REPO, env=_env(data), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            if _wait_until(job_state, 120, "the import job to run") == "finished":
                stages.append("after the end")
                continue
            time.sleep(rng.uniform(0.3, 5.0))  # from fetching the file to cataloguing the model
            db = sqlite3.connect(index_path, timeout=5)
            stages.append(db.execute("SELECT stage FROM jobs ORDER BY created_at LIMIT 1").fetchone()[0])
            db.close()
        finally:
            cli.kill()
            cli.wait()
    print(f"killed in the stages {stages}")
    final = subprocess.run(command, cwd=REPO, env=_env(data), capture_output=True, text=True, timeout=300)
    assert final.returncode == 0, final.stdout + final.stderr
    p = open_platform(settings_for(data), start_jobs=False, recover=False, upgrade_graphs=False)
    try:
        (model,) = p.index.list_models(include_hidden=True)
        assert model.status == "not_georeferenced" and model.element_count > 0
        assert p.graph.triple_count(vocab.model_iri(model.id)) == model.triple_count
        assert fsck.check(p).clean, fsck.check(p).problems
    finally:
        p.close()
