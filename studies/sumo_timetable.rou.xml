<?xml version="1.0" encoding="UTF-8"?>
<!-- A SUMO route file as a study's given timetable (studies/sumo_timetable.toml): ten EMUs on
     the example user line (networks/example_user_line), five each way. Times in s; a stop's
     `until` is its scheduled departure (a train does not leave before it), `arrival` its
     scheduled arrival, `duration` its least dwell (else the line's: line.toml dwell_s, or
     [timetable] dwell_s). Every train has a <stop> at every stop of its direction.
     Unimpeded, an EMU runs up from Station 1 to Station 2 in 95 s (then dwells 20 s) and on to
     Station 3 in 71 s; down from Station 3 to Station 2 in 72 s (dwell 30 s) and on in 93 s:
     the times below keep to that, with 10 s (up) and 8 s (down) of recovery at Station 2. -->
<routes>
    <vType id="emu" vClass="rail"/>       <!-- a train of the study's library: used as it is -->
    <vType id="emu_down" vClass="rail"/>  <!-- mapped in route_file_types -->

    <route id="up" edges="up_00 up_01 up_01b1 up_01b2 up_02 up_02b1 up_02b2 up_exit"/>
    <!-- a route's own stops are relative to each vehicle's depart (as in SUMO) -->
    <route id="down" edges="down_00 down_01 down_01b1 down_01b2 down_02 down_02b1 down_02b2 down_exit">
        <stop trainStop="down_st03" until="0"/>
        <stop trainStop="down_st02" arrival="72" until="110"/>
        <stop trainStop="down_st01" arrival="203" duration="30"/>
    </route>

    <!-- up: a train every 5 minutes, vehicles up.0 ... up.4; a flow's until and arrival are
         shifted by each vehicle's departure after begin (as in SUMO) -->
    <flow id="up" type="emu" route="up" begin="0" period="300" number="5">
        <stop trainStop="up_st01" until="0"/>
        <stop trainStop="up_st02" arrival="95" until="125"/>
        <stop trainStop="up_st03" arrival="196" duration="30"/>
    </flow>

    <vehicle id="down_1" type="emu_down" route="down" depart="150"/>
    <vehicle id="down_2" type="emu_down" route="down" depart="450"/>
    <vehicle id="down_3" type="emu_down" route="down" depart="750"/>
    <vehicle id="down_4" type="emu_down" route="down" depart="1050"/>
    <!-- a vehicle with its own route (from the first platform's edge to the last's: a run of
         the direction's route) and its own stops, at absolute times -->
    <vehicle id="down_5" type="emu_down" depart="1350">
        <route edges="down_00 down_01 down_01b1 down_01b2 down_02 down_02b1 down_02b2"/>
        <stop trainStop="down_st03" until="1350"/>
        <stop trainStop="down_st02" arrival="1422" until="1460"/>
        <stop trainStop="down_st01" arrival="1553" duration="30"/>
    </vehicle>
</routes>
