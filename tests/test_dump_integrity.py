"""Dump integrity: trims on resume, non-finite values, fields and contacts on the same frames.

Uses the committed LAMMPS shear-cell fixture (tests/data/postprocess/shear_cell: 6 frames of
300 grains and their contacts, written by LAMMPS).
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import postprocess as pp
from postprocess.reader import iter_dump_blocks
from segflow.run import _dedupe_thermo_header, _trim_dump, _trim_thermo

FIXTURE = Path(__file__).resolve().parent / "data" / "postprocess" / "shear_cell"


def _case(tmp_path: Path) -> Path:
    dst = tmp_path / "case"
    shutil.copytree(FIXTURE, dst)
    return dst


def _steps(path: Path) -> list[int]:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a trimmed dump has no truncated frame left
        return [b[0] for b in iter_dump_blocks(path)]


def test_trim_handles_a_frame_cut_anywhere_including_its_step_line(tmp_path):
    src = (FIXTURE / "particles.dump").read_bytes()
    last = src.rindex(b"ITEM: TIMESTEP")
    whole = _steps(FIXTURE / "particles.dump")
    assert whole == [0, 1000, 2000, 3000, 4000, 5000]
    p = tmp_path / "particles.dump"
    # every cut in the first lines of the last frame (the step line included: '5000' cut to
    # '5', '50', '500' would read as an earlier step), every 5th byte of the rest of its
    # header and a sample of cuts in its atom block
    header_end = src.index(b"ITEM: ATOMS", last) + 120
    cuts = (list(range(last + 1, last + 48)) + list(range(last + 48, header_end, 5))
            + list(range(header_end, len(src) - 1, 2999)))
    for cut in cuts:
        p.write_bytes(src[:cut])
        _trim_dump(p, first_bad_step=10**9)
        assert p.read_bytes() == src[:last], cut
    assert _steps(p) == whole[:-1]
    # a complete dump is cut before the first frame at or after the checkpoint step only
    p.write_bytes(src)
    _trim_dump(p, first_bad_step=3000)
    assert _steps(p) == [0, 1000, 2000]
    p.write_bytes(src)
    _trim_dump(p, first_bad_step=10**9)
    assert p.read_bytes() == src


def test_trim_thermo_drops_a_cut_row_and_repeated_headers(tmp_path):
    p = tmp_path / "thermo.tsv"
    head = "step\ttime\tatoms\tke\n"
    stage1 = "".join(f"{s}\t{s}\t10\t1.0\n" for s in (0, 100, 200))
    stage2 = "".join(f"{s}\t{s}\t10\t2.0\n" for s in (0, 50, 100, 150))
    p.write_text(head + stage1 + stage2 + "200\t2")  # killed while writing step 200
    # resumed from a checkpoint at step 100: its row goes too (the resumed run writes it again)
    _trim_thermo(p, resume_step=100)
    assert p.read_text() == head + stage1 + "".join(f"{s}\t{s}\t10\t2.0\n" for s in (0, 50))
    # the resumed run's fix print appends its title again: only the first header remains
    p.write_text(p.read_text() + head + "100\t100\t10\t2.0\n150\t150\t10\t2.0\n")
    _dedupe_thermo_header(p)
    text = p.read_text()
    assert text.count(head) == 1 and text.endswith(
        "50\t50\t10\t2.0\n100\t100\t10\t2.0\n150\t150\t10\t2.0\n")
    # a checkpoint between two rows keeps the rows before it
    p.write_text(head + stage1 + stage2)
    _trim_thermo(p, resume_step=120)
    assert p.read_text() == head + stage1 + "".join(f"{s}\t{s}\t10\t2.0\n" for s in (0, 50, 100))


@pytest.mark.parametrize("bad", ["nan", "-nan", "inf", "-inf"])
def test_non_finite_value_in_a_dump_names_frame_and_atom(bad, tmp_path):
    case = _case(tmp_path)
    p = case / "particles.dump"
    lines = p.read_text().splitlines(keepends=True)
    n = 300 + 9
    row = 2 * n + 9 + 17  # frame 2, 18th atom line
    cells = lines[row].split()
    atom = cells[0]
    cells[12] = bad  # zu
    lines[row] = " ".join(cells) + "\n"
    p.write_text("".join(lines))
    with pytest.raises(pp.DumpFormatError) as err:
        list(pp.iter_frames(case))
    msg = str(err.value)
    assert "frame 2 (step 2000)" in msg and f"atom id {atom} " in msg and "zu" in msg
    if bad == "nan":  # the MDAnalysis reader path is checked the same way
        with pytest.raises(pp.DumpFormatError, match=r"frame 2 \(step 2000\)"):
            list(pp.iter_frames(case, reader="mdanalysis", contacts=False))
    # the contacts too: a NaN force names the pair
    c = case / "contacts.dump"
    clines = c.read_text().splitlines(keepends=True)
    shutil.copy(FIXTURE / "particles.dump", p)
    k = next(i for i, ln in enumerate(clines) if ln.startswith("ITEM: ENTRIES")) + 3
    parts = clines[k].split()
    parts[2] = bad
    clines[k] = " ".join(parts) + "\n"
    c.write_text("".join(clines))
    with pytest.raises(pp.DumpFormatError, match=rf"contact of atoms {parts[0]} and {parts[1]}"):
        list(pp.iter_frames(case))


def test_contact_dump_cut_mid_file_is_an_error_not_fewer_frames(tmp_path):
    case = _case(tmp_path)
    c = case / "contacts.dump"
    text = c.read_text()
    third = [i for i in range(len(text)) if text.startswith("ITEM: TIMESTEP", i)][3]
    c.write_text(text[:third])  # contacts for frames 0-2 only, particles for 0-5
    with pytest.raises(pp.DumpFormatError, match=r"ends before step 3000 \(frame 3\)"):
        list(pp.iter_frames(case))
    # without contacts the particle frames are all there
    assert [f.step for f in pp.iter_frames(case, contacts=False)] == [
        0, 1000, 2000, 3000, 4000, 5000]
    assert np.isfinite(next(pp.iter_frames(case, contacts=False)).xu).all()


def _cut_inside_last_frame(path: Path) -> None:
    """Cut a dump in the middle of its last frame's data, as a killed writer leaves it."""
    text = path.read_bytes()
    last = text.rindex(b"ITEM: TIMESTEP")
    path.write_bytes(text[:last + (len(text) - last) // 2])


@pytest.mark.parametrize("which", ["particles.dump", "contacts.dump"])
def test_a_dump_cut_inside_its_last_frame_loses_that_frame_whichever_dump(which, tmp_path):
    """One accident, one answer: cut inside frame 5, either dump gives frames 0-4 with a
    TruncatedFrameWarning, and the fields of those 5 frames equal those of an intact case's
    first 5 frames (rtol 1e-12)."""
    case = _case(tmp_path)
    _cut_inside_last_frame(case / which)
    with pytest.warns(pp.TruncatedFrameWarning, match="last frame|cut inside"):
        steps = [f.step for f in pp.iter_frames(case)]
    assert steps == [0, 1000, 2000, 3000, 4000]
    with pytest.warns(pp.TruncatedFrameWarning):
        cut = pp.profile_fields(case, nbins=6, width=1.2, window=5)
    whole = pp.profile_fields(FIXTURE, nbins=6, width=1.2, window=5)
    assert cut.t.size == whole.t.size == 1
    np.testing.assert_allclose(cut.stress_contact, whole.stress_contact, rtol=1e-12,
                               atol=1e-12 * np.abs(whole.stress_contact).max())


def test_cut_gzip_and_fake_gzip_dumps(tmp_path):
    """A gzipped particle dump cut mid-stream (no end marker) keeps its whole frames with a
    TruncatedFrameWarning naming the file; a plain dump named .gz reads as plain text; a
    file that starts as gzip but holds garbage is one DumpFormatError naming it."""
    import gzip

    raw = (FIXTURE / "particles.dump").read_bytes()
    gz = gzip.compress(raw)
    p = tmp_path / "p.dump.gz"
    p.write_bytes(gz[: len(gz) * 2 // 3])
    with pytest.warns(pp.TruncatedFrameWarning, match=r"p\.dump\.gz"):
        steps = [b[0] for b in iter_dump_blocks(p)]
    assert steps == [0, 1000, 2000]            # frame 3 was cut (2/3 of the stream)
    p.write_bytes(raw)                         # not compressed, whatever the name says
    assert [b[0] for b in iter_dump_blocks(p)] == [0, 1000, 2000, 3000, 4000, 5000]
    p.write_bytes(b"\x1f\x8b" + bytes(range(256)) * 4)
    with pytest.raises(pp.DumpFormatError, match=r"p\.dump\.gz: cannot be read"):
        list(iter_dump_blocks(p))
