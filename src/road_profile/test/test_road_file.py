"""The `file` profile: a CSV road, linear between rows, and one-line errors naming file and line."""
import numpy as np
import pytest

from road_profile.road_file import RoadFileError, read_road_file
from road_profile.roads import make_road, road_height


def write(tmp_path, text, name="road.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_time_axis_is_interpolated_linearly_from_start_time(tmp_path):
    path = write(tmp_path, "time,height\n# a comment\n0.0, 0.0\n1.0, 0.02\n\n3.0, -0.02  # dip\n")
    road = make_road("file", road_file=path, start_time=0.5)
    assert road_height(road, 0.4) == 0.0                              # 0 before start_time
    assert road_height(road, 1.0) == pytest.approx(0.01)              # file t = 0.5: half way to 0.02
    assert road_height(road, 2.5) == pytest.approx(0.0)               # file t = 2.0: between 0.02 and -0.02
    assert road_height(road, 10.0) == pytest.approx(-0.02)            # held after the last row
    np.testing.assert_allclose(road_height(road, np.array([1.0, 2.5])), [0.01, 0.0], atol=1e-15)


def test_distance_axis_is_driven_at_the_vehicle_speed_and_counted_from_the_first_row(tmp_path):
    path = write(tmp_path, "100.0,0.0\n110.0,0.05\n120.0,0.0\n")   # a 20 m long bump starting at 100 m
    road = make_road("file", road_file=path, road_file_axis="distance", vehicle_speed=5.0,
                        start_time=0.0)
    assert road_height(road, 1.0) == pytest.approx(0.025)   # 5 m in
    assert road_height(road, 2.0) == pytest.approx(0.05)    # 10 m in: the crest
    assert road_height(road, 3.0) == pytest.approx(0.025)


def test_an_edited_file_is_read_again_by_the_next_road_and_a_built_road_keeps_its_own(tmp_path):
    path = write(tmp_path, "0,0\n1,0.01\n")
    road = make_road("file", road_file=path, start_time=0.0)
    assert road_height(road, 1.0) == pytest.approx(0.01)
    write(tmp_path, "0,0\n1,0.03\n2,0.03\n")
    assert road_height(make_road("file", road_file=path, start_time=0.0), 1.0) == pytest.approx(0.03)
    assert road_height(road, 1.0) == pytest.approx(0.01)  # read when it was built, as a node reads it at start-up


@pytest.mark.parametrize("text,where,message", [
    ("time,height\n0,0\n1,abc\n", ":3:", "not a number: '1,abc'"),
    ("0,0\n1,0.1,7\n", ":2:", "expected 2 comma-separated columns, got 3"),
    ("0,0\n1,0.1\n1,0.2\n", ":3:", "the first column must increase (1.0 then 1.0)"),
    ("0,0\n1,nan\n", ":2:", "values must be finite"),
    ("time,height\n0,0\n", ":", "needs at least 2 data rows, found 1"),
    ("", ":", "needs at least 2 data rows, found 0"),
])
def test_a_malformed_file_is_one_line_naming_file_and_line(tmp_path, text, where, message):
    path = write(tmp_path, text)
    with pytest.raises(RoadFileError) as error:
        read_road_file(path)
    text = str(error.value)
    assert text.startswith(path + where) and message in text and "\n" not in text


def test_a_missing_file_or_none_given_is_refused_when_the_road_is_built(tmp_path):
    missing = str(tmp_path / "nope.csv")
    with pytest.raises(RoadFileError, match=f"^{missing}: cannot read road file: No such file or directory$"):
        make_road("file", road_file=missing)
    with pytest.raises(RoadFileError, match="profile 'file' needs the parameter road_file:=ROAD.csv"):
        make_road("file")


def test_bad_axis_is_refused():
    with pytest.raises(ValueError, match="road_file_axis must be one of time, distance, got 'space'"):
        make_road("file", road_file_axis="space")


def test_a_file_with_more_rows_than_the_cap_is_refused_at_the_first_row_over(tmp_path, monkeypatch):
    monkeypatch.setattr("road_profile.road_file.MAX_ROWS", 3)
    path = write(tmp_path, "time,height\n0,0\n1,0.01\n2,0\n3,0.01\n4,0\n")
    with pytest.raises(RoadFileError) as error:
        read_road_file(path)
    assert str(error.value) == f"{path}:5: more than 3 data rows, the most a road file may have"
    assert read_road_file(write(tmp_path, "0,0\n1,0.01\n2,0\n", "three.csv"))[0].tolist() == [0.0, 1.0, 2.0]


def test_a_file_over_the_byte_cap_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    monkeypatch.setattr("road_profile.road_file.MAX_BYTES", 16)
    path = write(tmp_path, "0,0\n1,0.01\n2,0.02\n3,0\n")   # 24 bytes
    with pytest.raises(RoadFileError) as error:
        read_road_file(path)
    assert str(error.value) == f"{path}: over the 16 bytes a road file may have (and at most 1,000,000 rows)"
