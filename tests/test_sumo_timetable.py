"""Timetables from SUMO route files: the reader (flows expanded as SUMO does, stop times offset),
the study's reading of them (direction, train, stops; every refusal naming the file), a given
train's schedule in the state machine, and the delay table's arithmetic."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from capacity.core.errors import StudyError
from capacity.model.track import Station, TrackDatabase
from capacity.run.delays import delay_frame, most_delayed, timetable_probe
from capacity.run.plans import timetable_of
from capacity.run.records import Passage, RunRecords, RunTime
from capacity.run.spec import StopTime, Timetable, TrainSchedule
from capacity.study.load import load_study
from capacity.study.schema import Study
from networks.sumo_timetable import (
    EXAMPLE_ROUTE_FILE,
    MAX_VEHICLES,
    RouteFileError,
    read_route_file,
)
from networks.user import EXAMPLE_FOLDER
from traci_control.trains import Phase, TrainState, advance

UP = "up_00 up_01 up_01b1 up_01b2 up_02 up_02b1 up_02b2 up_exit"
DOWN = "down_00 down_01 down_01b1 down_01b2 down_02 down_02b1 down_02b2 down_exit"
UP_STOPS = ('<stop trainStop="up_st01" until="{t0}"/><stop trainStop="up_st02" until="{t1}"/>'
            '<stop trainStop="up_st03" duration="30"/>')


def routes(body: str) -> str:
    return f'<routes>\n<vType id="emu"/>\n<route id="up" edges="{UP}"/>\n{body}\n</routes>\n'


def up_vehicle(vid: str = "v", depart: str = "0", extra: str = "", type_: str = "emu") -> str:
    stops = UP_STOPS.format(t0=depart, t1="200")
    return f'<vehicle id="{vid}" type="{type_}" route="up" depart="{depart}" {extra}>{stops}' \
           "</vehicle>"


def read(tmp_path: Path, xml: str) -> tuple:  # type: ignore[type-arg]
    path = tmp_path / "t.rou.xml"
    path.write_text(xml, encoding="utf-8")
    return read_route_file(path)


def study(tmp_path: Path, xml: str, timetable: str = "") -> Path:
    """A study on the example user line whose route file is ``xml``."""
    (tmp_path / "t.rou.xml").write_text(xml, encoding="utf-8")
    path = tmp_path / "study.toml"
    path.write_text(f'[network]\nname = "user"\nfolder = "{EXAMPLE_FOLDER}"\n'
                    f'[timetable]\nroute_file = "t.rou.xml"\n{timetable}\n'
                    '[[schemes]]\ntype = "moving-block-worst-case"\n', encoding="utf-8")
    return path


def refusal(path: Path) -> StudyError:
    with pytest.raises(StudyError) as info:
        load_study(path)
    return info.value


# --- the reader: SUMO's flows and stop times ----------------------------------------------------

def test_the_example_route_file_gives_ten_trains_both_ways() -> None:
    """studies/sumo_timetable.rou.xml: a flow of five up, five vehicles down."""
    vehicles = read_route_file(EXAMPLE_ROUTE_FILE)
    assert [v.vehicle_id for v in vehicles if v.edges[0] == "up_00"] == [
        "up.0", "up.1", "up.2", "up.3", "up.4"]
    assert sorted(v.vehicle_id for v in vehicles if v.edges[0] == "down_00") == [
        "down_1", "down_2", "down_3", "down_4", "down_5"]


@pytest.mark.parametrize(("attrs", "departs"), [
    ('begin="0" period="300" number="3"', [0.0, 300.0, 600.0]),
    ('begin="100" end="1000" period="300"', [100.0, 400.0, 700.0]),  # depart before end
    ('begin="0" end="900" period="300"', [0.0, 300.0, 600.0]),  # end itself excluded
    ('begin="0" end="1000" number="4"', [0.0, 250.0, 500.0, 750.0]),  # (end - begin) / number
    ('begin="0" vehsPerHour="12" number="2"', [0.0, 300.0]),  # 3600 / 12
    ('period="7200"', [k * 7200.0 for k in range(12)]),  # begin 0, end 24 h
])
def test_a_flow_departs_as_sumo_spaces_it(tmp_path: Path, attrs: str, departs: list[float]
                                         ) -> None:
    """SUMOVehicleParserHelper's rules: period, vehsPerHour or (end - begin) / number; the
    count from number or ceil((end - begin) / period); ids <flow>.<k>."""
    vehicles = read(tmp_path, routes(f'<flow id="f" type="emu" route="up" {attrs}>'
                                     '<stop trainStop="up_st02" until="50"/></flow>'))
    assert [v.depart_s for v in vehicles] == departs
    assert [v.vehicle_id for v in vehicles] == [f"f.{k}" for k in range(len(departs))]


def test_a_flows_stop_times_shift_with_each_vehicle_and_a_routes_with_its_depart(
        tmp_path: Path) -> None:
    """A flow's own until/arrival move by k * period; a route's stops count from depart."""
    xml = (f'<routes><route id="r" edges="{UP}"><stop trainStop="up_st01" until="10"/></route>'
           '<flow id="f" route="r" begin="60" period="300" number="2">'
           '<stop trainStop="up_st02" arrival="150" until="180" duration="20"/></flow></routes>')
    first, second = read(tmp_path, xml)
    assert [(s.stop_id, s.until_s) for s in first.stops] == [("up_st01", 70.0),
                                                              ("up_st02", 180.0)]
    assert [(s.until_s, s.arrival_s, s.duration_s) for s in second.stops] == [
        (370.0, None, None), (480.0, 450.0, 20.0)]
    assert first.type_id == "DEFAULT_VEHTYPE"  # no type: SUMO's default


@pytest.mark.parametrize(("xml", "where", "says"), [
    ("<routes><vehicle id='v'", "XML", "not a readable XML file"),
    ("<additional/>", "<additional>", "must be <routes>"),
    (routes(""), "<routes>", "no vehicles"),
    (routes('<trip id="t" depart="0" from="a" to="b"/>'), "<trip>", "not read here"),
    (routes('<vehicle id="v" route="up" depart="soon"><stop trainStop="up_st01" until="0"/>'
            '</vehicle>'), "vehicle 'v' depart", "is not a number"),
    (routes('<vehicle id="v" route="nowhere" depart="0"/>'), "vehicle 'v' route",
     "no <route id='nowhere'>"),
    (routes('<vehicle id="v" depart="0" from="up_00" to="up_exit"/>'), "vehicle 'v' route",
     "need routing"),
    (routes('<flow id="f" route="up" probability="0.1"/>'), "flow 'f'", "random flow"),
    (routes('<flow id="f" route="up" period="10" end="100" number="3"/>'), "flow 'f'",
     "end or number, not both"),
    (routes(f'<flow id="f" route="up" period="1" number="{MAX_VEHICLES + 1}"/>'), "flow 'f'",
     f"more than {MAX_VEHICLES} vehicles"),
    (routes('<vehicle id="v" route="up" depart="0"><stop trainStop="up_st01"/></vehicle>'),
     "vehicle 'v' stop[0]", "needs duration or until"),
    (routes('<vehicle id="v" route="up" depart="0"><stop lane="up_00_0" duration="5"/>'
            '</vehicle>'), "vehicle 'v' stop[0]", "one busStop or trainStop"),
    (routes('<vehicle id="v" route="up" depart="0"><stop trainStop="up_st01" until="-4"/>'
            '</vehicle>'), "vehicle 'v' stop[0] until", ">= 0"),
    (routes(up_vehicle() + up_vehicle()), "vehicle 'v'", "also vehicle 'v''s"),
])
def test_a_bad_route_file_is_refused_naming_the_element(tmp_path: Path, xml: str, where: str,
                                                       says: str) -> None:
    """Every way a file cannot be a timetable: one error naming the element and attribute."""
    with pytest.raises(RouteFileError) as info:
        read(tmp_path, xml)
    assert info.value.where == where and says in info.value.problem


# --- the study: direction, train and stops of each vehicle ---------------------------------------

def test_a_route_file_becomes_the_studys_departures(tmp_path: Path) -> None:
    """Each vehicle: its direction by its edges, its train by its vType, its name, its
    departure from its first stop max(depart + duration, until), its later stops' times."""
    xml = routes(up_vehicle("a", "0") + '<vehicle id="b" type="emu" route="up" depart="100">'
                 '<stop trainStop="up_st01" duration="30" until="110"/>'
                 '<stop trainStop="up_st02" arrival="240" until="260" duration="25"/>'
                 '<stop trainStop="up_st03" arrival="330" duration="30"/></vehicle>')
    loaded = load_study(study(tmp_path, xml))
    a, b = loaded.timetable.departures
    assert (a.name, a.direction, a.train, a.time_s) == ("a", "up", "emu", 0.0)
    assert (b.name, b.time_s) == ("b", 130.0)  # 100 + 30 s at its first stop, after until 110
    assert [(s.stop, s.arrival_s, s.until_s, s.dwell_s) for s in b.stops] == [
        ("up_st02", 240.0, 260.0, 25.0), ("up_st03", 330.0, None, 30.0)]
    assert loaded.timetable.route_file == str((tmp_path / "t.rou.xml").resolve())


def test_a_route_inside_the_directions_route_matches_it(tmp_path: Path) -> None:
    """A route from the first platform's edge to the last's (no exit track) is a run of up."""
    run = " ".join(UP.split()[:-1])
    xml = routes(up_vehicle().replace('route="up"', "").replace(
        "<stop", f'<route edges="{run}"/><stop', 1))
    assert load_study(study(tmp_path, xml)).timetable.departures[0].direction == "up"


def test_a_vehicle_on_no_directions_route_is_refused_naming_it(tmp_path: Path) -> None:
    """Edges that are no run of a direction's route: the vehicle and its route named."""
    xml = routes('<vehicle id="stray" type="emu" depart="0"><route edges="up_01 down_02"/>'
                 '<stop trainStop="up_st02" until="9"/></vehicle>')
    err = refusal(study(tmp_path, xml))
    assert err.path.endswith("t.rou.xml") and err.field == "vehicle 'stray' route"
    assert "up_01 down_02" in err.problem


def test_a_vtype_maps_to_a_train_by_name_or_by_route_file_types(tmp_path: Path) -> None:
    """vType "emu" is the library EMU itself; "unit" only with route_file_types."""
    xml = routes(up_vehicle("a") + up_vehicle("b", "300", type_="unit"))
    err = refusal(study(tmp_path, xml))
    assert err.field == "vehicle 'b' type" and "'unit'" in err.problem
    loaded = load_study(study(tmp_path, xml, 'route_file_types = { unit = "rolling_stock" }'))
    assert [d.train for d in loaded.timetable.departures] == ["emu", "rolling_stock"]
    assert [t.name for t in loaded.train_types()] == ["emu", "lrv"]


@pytest.mark.parametrize(("timetable", "field", "says"), [
    ('route_file_types = { tram = "emu" }', "timetable.route_file_types.tram", "no vehicle"),
    ('route_file_types = { emu = "monorail" }', "timetable.route_file_types.emu",
     "unknown train 'monorail'"),
    ('departures = [{ time_s = 0, direction = "up" }]', "timetable.route_file", "not both"),
])
def test_the_route_file_keys_are_checked(tmp_path: Path, timetable: str, field: str,
                                         says: str) -> None:
    """A mapping of a vType no vehicle has, to no train; departures beside a route file."""
    err = refusal(study(tmp_path, routes(up_vehicle()), timetable))
    assert err.path.endswith("study.toml") and f"{field}: " in str(err) and says in str(err)


@pytest.mark.parametrize(("stops", "says"), [
    ('<stop trainStop="up_st01" until="0"/><stop trainStop="down_st02" until="9"/>',
     "down_st02 is not a stop of direction up"),
    ('<stop trainStop="up_st02" until="0"/><stop trainStop="up_st01" until="9"/>',
     "up_st01 comes before up_st02"),
    ('<stop trainStop="up_st01" until="0"/><stop trainStop="up_st03" duration="30"/>',
     "has no <stop> at up_st02"),
])
def test_a_vehicles_stops_must_be_its_directions_in_order(tmp_path: Path, stops: str,
                                                          says: str) -> None:
    """Stops off the direction, out of order or missing one: refused naming the vehicle."""
    xml = routes(f'<vehicle id="v" type="emu" route="up" depart="0">{stops}</vehicle>')
    err = refusal(study(tmp_path, xml))
    assert err.path.endswith("t.rou.xml") and err.field == "vehicle 'v' stop"
    assert says in err.problem


def test_a_reader_error_names_the_route_file(tmp_path: Path) -> None:
    """Bad XML under a study: exit-2 error naming the route file, not the study."""
    err = refusal(study(tmp_path, "<routes><vehicle"))
    assert err.path == str((tmp_path / "t.rou.xml").resolve()) and err.field == "XML"


def test_a_route_file_needs_a_user_network(tmp_path: Path) -> None:
    """The generated line's edges are its own: a route file is matched to a user line's."""
    path = tmp_path / "study.toml"
    path.write_text('[timetable]\nroute_file = "t.rou.xml"\n'
                    '[[schemes]]\ntype = "moving-block-worst-case"\n', encoding="utf-8")
    err = refusal(path)
    assert err.field == "timetable.route_file" and "user network" in err.problem


def test_named_trains_are_all_or_none_and_stops_need_stopping() -> None:
    """departures: a name for every train or none; stops only where trains stop."""
    base = {"schemes": [{"type": "moving-block-worst-case"}]}
    with pytest.raises(ValueError, match="name every train or none"):
        Study.model_validate(base | {"timetable": {"departures": [
            {"time_s": 0, "direction": "up", "name": "a"}, {"time_s": 9, "direction": "up"}]}})
    with pytest.raises(ValueError, match="stops need stop_at_stations"):
        Study.model_validate(base | {"timetable": {"stop_at_stations": False, "departures": [
            {"time_s": 0, "direction": "up", "stops": [{"stop": "up_st02", "until_s": 9}]}]}})


# --- the schedule in the run ---------------------------------------------------------------------

def test_a_given_train_stands_until_its_scheduled_departure() -> None:
    """At a stop with until_s, the train leaves at max(arrival + dwell, until), as SUMO."""
    running = TrainState(Phase.RUNNING, 1, 0.0, moving=True)
    stops_m, dwells = (0.0, 1000.0, 2000.0), (0.0, 20.0, 30.0)
    held, _ = advance(running, 1000.0, 0.0, 95.0, 1.0, stops_m, True, dwells,
                      not_before_s=(-math.inf, 125.0, -math.inf))
    free, _ = advance(running, 1000.0, 0.0, 95.0, 1.0, stops_m, True, dwells)
    late, _ = advance(running, 1000.0, 0.0, 130.0, 1.0, stops_m, True, dwells,
                      not_before_s=(-math.inf, 125.0, -math.inf))
    assert (held.dwell_until_s, free.dwell_until_s, late.dwell_until_s) == (125.0, 115.0, 150.0)


def test_given_ids_are_the_names_else_the_direction_numbering() -> None:
    """Named trains keep their names; a timetable without schedules keeps its run key."""
    plain = Timetable(180.0, 1, 30.0, ("up", "down"), True,
                      departures=((60.0, "up", 0), (0.0, "up", 0), (0.0, "down", 0)))
    assert plain.given_ids() == ("up_001", "up_000", "down_000")
    assert "schedules" not in repr(plain)
    named = Timetable(180.0, 1, 30.0, ("up",), True, departures=((0.0, "up", 0),),
                      schedules=(TrainSchedule("IC 1", (StopTime("up_st02", 20.0, 125.0),)),))
    assert named.given_ids() == ("IC 1",)


# --- the delays ----------------------------------------------------------------------------------

def _track() -> TrackDatabase:
    stations = tuple(Station(f"up_st0{k + 1}", f"Station {k + 1}", 300.0 + 1000.0 * k,
                             50.0 + 1000.0 * k) for k in range(3))
    return TrackDatabase(direction="up", edges=("e",), edge_start_m=(0.0,), length_m=3000.0,
                         speed_starts_m=(0.0,), speed_limits_mps=(20.0,), grade_starts_m=(0.0,),
                         grades_pct=(0.0,), stations=stations)


def _records(train: str, times: list[tuple[float, float]], scheduled_s: float,
             purpose: str = "timetable") -> RunRecords:
    """A run of one train up: (arrival, departure) at each station."""
    passages = tuple(Passage(train, "up", f"Station {k + 1}", k, a, d)
                     for k, (a, d) in enumerate(times))
    end_s = times[-1][0]
    return RunRecords(purpose, "mb", 180.0, passages,
                      (RunTime(train, "up", scheduled_s, end_s, "emu"),), 0, 0.0, 0,
                      tracks={"up": _track()})


def test_delays_against_the_schedule_and_the_lone_run(tmp_path: Path) -> None:
    """Given times where the schedule has them; the last arrival otherwise from the lone run:
    the last scheduled departure + the lone train's time from there + the extra dwell."""
    given = Study.model_validate({
        "schemes": [{"type": "moving-block-worst-case"}],
        "timetable": {"directions": ["up"], "departures": [
            {"time_s": 100, "direction": "up", "train": "emu", "name": "t1",
             "stops": [{"stop": "up_st02", "arrival_s": 190, "until_s": 230}]},
            {"time_s": 500, "direction": "up", "train": "emu", "name": "t2",
             "stops": [{"stop": "up_st02", "dwell_s": 50}]}]}})
    lone = _records("up_000", [(math.nan, 1.0), (95.0, 115.0), (186.0, math.nan)], 0.0,
                    "unimpeded")
    run = RunRecords("tt", "mb", 180.0, (
        *_records("t1", [(math.nan, 101.0), (195.0, 230.0), (301.0, math.nan)], 100.0).passages,
        *_records("t2", [(math.nan, 501.0), (595.0, 645.0), (716.0, math.nan)], 500.0).passages),
        (), 0, 0.0, 0, tracks={"up": _track()})
    frame = delay_frame(given, run, [lone])
    rows = {(r.train, r.stop, r.event): (r.scheduled_s, r.delay_s, r.scheduled_by)
            for r in frame.itertuples()}
    assert rows[("t1", "up_st02", "arrival")] == (190.0, 5.0, "given")
    assert rows[("t1", "up_st02", "departure")] == (230.0, 0.0, "given")
    # from its departure at 230: the lone train's 186 - 115 = 71 s to Station 3
    assert rows[("t1", "up_st03", "arrival")] == (301.0, 0.0, "lone run")
    # 500 + 186 s, and 30 s more dwell at Station 2 than the lone train's 20 s
    assert rows[("t2", "up_st03", "arrival")] == (716.0, 0.0, "lone run")
    assert rows[("t2", "up_st01", "departure")] == (500.0, 1.0, "given")
    assert list(frame["scheduled_s"]) == sorted(frame["scheduled_s"])
    assert timetable_probe(frame, 0.02).passed
    assert most_delayed(frame) == "t1 +5 s at up_st02 (arrival)"


def test_a_train_late_at_its_last_stop_makes_the_timetable_late() -> None:
    """Late by more than the tolerance of its scheduled run time: not passed; a train that
    never arrived: infinitely late."""
    given = Study.model_validate({
        "schemes": [{"type": "moving-block-worst-case"}],
        "timetable": {"directions": ["up"], "departures": [
            {"time_s": 0, "direction": "up", "train": "emu", "name": "t",
             "stops": [{"stop": "up_st03", "arrival_s": 150}]}]}})
    run = _records("t", [(math.nan, 1.0), (95.0, 115.0), (186.0, math.nan)], 0.0)
    probe = timetable_probe(delay_frame(given, run, []), 0.02)
    assert not probe.passed and probe.max_excess == pytest.approx(36.0 / 150.0)
    gone = _records("t", [(math.nan, 1.0)], 0.0)
    assert timetable_probe(delay_frame(given, gone, []), 0.02).max_excess == math.inf
    assert timetable_of(given).given_ids() == ("t",)


# --- the example, validated and run -------------------------------------------------------------

STUDIES = Path(__file__).resolve().parent.parent / "studies"
#: down_3 scheduled too tight: due at Station 2 50 s after leaving Station 3 (it takes 72 s),
#: away at +80 s (it dwells 30 s) and at Station 1 at +150 s (it takes 93 s more).
TIGHT_DOWN_3 = f"""<vehicle id="down_3" type="emu_down" depart="750">
        <route edges="{DOWN}"/>
        <stop trainStop="down_st03" until="750"/>
        <stop trainStop="down_st02" arrival="800" until="830"/>
        <stop trainStop="down_st01" arrival="900" duration="30"/>
    </vehicle>"""


def test_the_example_study_validates(capsys: pytest.CaptureFixture[str]) -> None:
    """studies/sumo_timetable.toml and its route file pass every check ``run`` makes."""
    from capacity_cli import main
    assert main(["validate", str(STUDIES / "sumo_timetable.toml")]) == 0
    assert "sumo_timetable.toml: ok" in capsys.readouterr().out


@pytest.mark.integration
def test_ten_trains_from_a_route_file_run_and_each_reports_its_delay(tmp_path: Path) -> None:
    """The example's ten trains with down_3 scheduled too tight: every other train keeps its
    schedule to the second (its first departure one step late: it is put on the track during
    that step), down_3 is late by what its schedule lacks, and the timetable is late."""
    from capacity.run.results import load_table
    from capacity_cli import main
    xml = (STUDIES / "sumo_timetable.rou.xml").read_text(encoding="utf-8")
    plain = '<vehicle id="down_3" type="emu_down" route="down" depart="750"/>'
    assert plain in xml
    (tmp_path / "sumo_timetable.rou.xml").write_text(xml.replace(plain, TIGHT_DOWN_3))
    text = (STUDIES / "sumo_timetable.toml").read_text(encoding="utf-8")
    text = text.replace('"../networks/example_user_line"', f'"{EXAMPLE_FOLDER}"').replace(
        '"sbd/thurston_table2.toml"', f'"{STUDIES / "sbd" / "thurston_table2.toml"}"')
    (tmp_path / "study.toml").write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "study.toml"), "--out", str(out), "--jobs", "2"]) == 0
    delays = load_table(out, "train_delays")
    assert set(delays["scheme"]) == {"moving-block-worst-case", "moving-block-statistical"}
    for _, scheme in delays.groupby("scheme"):
        assert scheme["train"].nunique() == 10 and scheme["delay_s"].notna().all()
        on_time = scheme[scheme["train"] != "down_3"]
        first = on_time["stop_index"] == 0
        assert (on_time.loc[first, "delay_s"] == 1.0).all()  # one step, at insertion
        assert (on_time.loc[~first, "delay_s"] == 0.0).all()
        late = scheme[scheme["train"] == "down_3"].set_index(["stop", "event"])["delay_s"]
        # at Station 2 at 750 + 72 s, not 800; away 30 s later, not at 830; at Station 1 93 s
        # after that, not at 900
        assert late[("down_st02", "arrival")] == pytest.approx(22.0, abs=1.0)
        assert late[("down_st02", "departure")] == pytest.approx(22.0, abs=1.0)
        assert late[("down_st01", "arrival")] == pytest.approx(45.0, abs=1.0)
    summary = load_table(out, "summary")
    assert summary["status"].str.startswith("timetable late, worst delay 30.0%").all()
    worst = "most delayed down_3 +45 s at down_st01"
    assert summary["status"].str.contains(worst, regex=False).all()
    assert "<h3>train_delays</h3>" in (out / "report.html").read_text(encoding="utf-8")
