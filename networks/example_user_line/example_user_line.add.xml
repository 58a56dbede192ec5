<?xml version="1.0" encoding="UTF-8"?>
<additional>
    <trainStop id="up_st01" lane="up_00_0" startPos="50" endPos="300" name="Station 1" friendlyPos="true"/>
    <trainStop id="up_st02" lane="up_01b2_0" startPos="150" endPos="400" name="Station 2" friendlyPos="true"/>
    <trainStop id="up_st03" lane="up_02b2_0" startPos="50" endPos="300" name="Station 3" friendlyPos="true"/>
    <trainStop id="down_st03" lane="down_00_0" startPos="50" endPos="300" name="Station 3" friendlyPos="true"/>
    <trainStop id="down_st02" lane="down_01b2_0" startPos="50" endPos="300" name="Station 2" friendlyPos="true"/>
    <trainStop id="down_st01" lane="down_02b2_0" startPos="50" endPos="300" name="Station 1" friendlyPos="true"/>
</additional>
