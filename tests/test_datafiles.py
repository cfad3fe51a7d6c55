"""Loader validation: every malformed-file case names file, column and row."""
import json

import numpy as np
import pytest

import b1ctrl
from b1ctrl.aircraft.datafiles import load_data, read_csv_table, write_atomic


def _edit_csv(path, fn):
    lines = path.read_text().splitlines()
    path.write_text("\n".join(fn(lines)) + "\n")


def _data_rows(lines):
    return [i for i, ln in enumerate(lines) if ln and not ln.startswith("#")][1:]


def test_bundled_data_loads():
    d = load_data()
    assert d.alpha_rad.size >= 31 and np.all(np.diff(d.alpha_rad) > 0)


def test_round_trip_copy_is_valid_data_dir(data_copy):
    ac = b1ctrl.aircraft("C0", data=data_copy)
    ref = b1ctrl.aircraft("C0")
    assert ac.trim(alpha_deg=3).delta_sht_deg == pytest.approx(ref.trim(alpha_deg=3).delta_sht_deg, abs=1e-12)
    assert ac.data_dir == data_copy.resolve()


def test_missing_directory(tmp_path):
    with pytest.raises(b1ctrl.DataError, match="not a directory"):
        b1ctrl.aircraft("C0", data=tmp_path / "nope")


def test_missing_json(data_copy):
    (data_copy / "aircraft.json").unlink()
    with pytest.raises(b1ctrl.DataError, match="aircraft.json: file not found"):
        b1ctrl.aircraft("C0", data=data_copy)


def test_invalid_json(data_copy):
    (data_copy / "aircraft.json").write_text("{ not json")
    with pytest.raises(b1ctrl.DataError, match=r"invalid JSON at line 1"):
        b1ctrl.aircraft("C0", data=data_copy)


@pytest.mark.parametrize("path,value,match", [
    (("mass", "M_kg"), -1, "'M_kg' must be a positive number"),
    (("geometry", "c_m"), "abc", "'c_m' must be a positive number"),
    (("flight_condition", "V_T_mps"), None, "'V_T_mps' must be a positive number"),
    (("schema",), "other/2", "'schema' must be"),
])
def test_bad_json_values(data_copy, path, value, match):
    meta = json.loads((data_copy / "aircraft.json").read_text())
    d = meta
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    (data_copy / "aircraft.json").write_text(json.dumps(meta))
    with pytest.raises(b1ctrl.DataError, match=match):
        b1ctrl.aircraft("C0", data=data_copy)


def test_missing_column(data_copy):
    p = data_copy / "aero_rigid.csv"
    _edit_csv(p, lambda L: [",".join(c for c in ln.split(",") if "CM_q" not in c) if not ln.startswith("#") and "alpha [" in ln
                            else (",".join(ln.split(",")[:-1]) if not ln.startswith("#") else ln) for ln in L])
    with pytest.raises(b1ctrl.DataError, match=r"aero_rigid.csv: missing required column 'CM_q \[1/rad\]'"):
        b1ctrl.aircraft("C0", data=data_copy)


def test_wrong_unit(data_copy):
    p = data_copy / "aero_rigid.csv"
    _edit_csv(p, lambda L: [ln.replace("CZ_alpha [1/rad]", "CZ_alpha [1/deg]") for ln in L])
    with pytest.raises(b1ctrl.DataError, match=r"column 'CZ_alpha' has unit \[1/deg\], expected \[1/rad\]"):
        b1ctrl.aircraft("C0", data=data_copy)


def test_non_number_cell_names_column_and_row(data_copy):
    p = data_copy / "aero_rigid.csv"

    def fn(L):
        r = _data_rows(L)[4]
        cells = L[r].split(",")
        cells[1] = "oops"
        L[r] = ",".join(cells)
        return L

    _edit_csv(p, fn)
    with pytest.raises(b1ctrl.DataError, match=r"aero_rigid.csv: column 'CZ0', data row 5: 'oops' is not a number"):
        b1ctrl.aircraft("C0", data=data_copy)


def test_nan_cell(data_copy):
    p = data_copy / "aero_rigid.csv"

    def fn(L):
        r = _data_rows(L)[2]
        cells = L[r].split(",")
        cells[3] = "nan"
        L[r] = ",".join(cells)
        return L

    _edit_csv(p, fn)
    with pytest.raises(b1ctrl.DataError, match=r"column 'CZ_delta_sht', data row 3: non-finite"):
        b1ctrl.aircraft("C0", data=data_copy)


def test_empty_cell(data_copy):
    p = data_copy / "aero_rigid.csv"

    def fn(L):
        r = _data_rows(L)[0]
        cells = L[r].split(",")
        cells[2] = ""
        L[r] = ",".join(cells)
        return L

    _edit_csv(p, fn)
    with pytest.raises(b1ctrl.DataError, match=r"column 'CZ_alpha', data row 1: empty cell"):
        b1ctrl.aircraft("C0", data=data_copy)


def test_non_increasing_alpha(data_copy):
    p = data_copy / "aero_rigid.csv"

    def fn(L):
        r = _data_rows(L)
        L[r[3]], L[r[4]] = L[r[4]], L[r[3]]
        return L

    _edit_csv(p, fn)
    with pytest.raises(b1ctrl.DataError, match=r"'alpha' must be strictly increasing; data row 5"):
        b1ctrl.aircraft("C0", data=data_copy)


def test_ragged_row(data_copy):
    p = data_copy / "aero_rigid.csv"

    def fn(L):
        r = _data_rows(L)[1]
        L[r] = L[r] + ",1.0"
        return L

    _edit_csv(p, fn)
    with pytest.raises(b1ctrl.DataError, match=r"data row 2 has 12 cells, header has 11"):
        b1ctrl.aircraft("C0", data=data_copy)


def test_flexible_needs_elastic_table(data_copy):
    with pytest.raises(b1ctrl.DataError, match="flexible configurations need one"):
        b1ctrl.aircraft("C1", data=data_copy)


def test_elastic_table_errors(synthetic_dir):
    p = synthetic_dir / "aero_elastic.csv"
    txt = p.read_text()
    p.write_text(txt.replace("\nM,", "\nQ,"))
    with pytest.raises(b1ctrl.DataError, match=r"aero_elastic.csv: column 'equation' must contain row 'M'"):
        b1ctrl.aircraft("C1", data=synthetic_dir)
    p.write_text(txt)
    lines = txt.splitlines()
    zi = [i for i, ln in enumerate(lines) if ln.startswith("Z,")][0]
    cells = lines[zi].split(",")
    cells[2] = "0.5"  # alpha term on the Z row: not allowed (rigid part comes from the table)
    lines[zi] = ",".join(cells)
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(b1ctrl.DataError, match=r"column 'alpha', row 'Z': must be blank"):
        b1ctrl.aircraft("C1", data=synthetic_dir)


def test_header_format(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("alpha [deg],bad header!\n1,2\n")
    with pytest.raises(b1ctrl.DataError, match=r"header column 2 'bad header!'"):
        read_csv_table(p)


def test_write_atomic_leaves_no_partial_file(tmp_path):
    p = tmp_path / "x.txt"
    write_atomic(p, "one")
    with pytest.raises(TypeError):
        write_atomic(p, 12345)  # not str/bytes: the write fails midway
    assert p.read_text() == "one"
    assert [f.name for f in tmp_path.iterdir()] == ["x.txt"]
