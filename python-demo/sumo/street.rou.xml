<?xml version="1.0" encoding="UTF-8"?>
<!-- The pedestrians of the scene (SUMO's own pedestrian model moves them) and the robot's vehicle
     type. The robot itself is added by sumo_demo.py and moved with moveToXY every step.
     They walk along the street in both directions, each walk split into stages of 6 m (a person
     going from shop door to shop door), so that SUMO knows a near walking goal: the current
     stage's arrival position. The striping model keeps them on the south
     side (y from about -5.2 to -3.3) and spreads them over stripes where they meet. The robot
     crosses that stream from the north side to a door south of the street. -->
<routes>
    <vType id="robot" vClass="delivery" length="0.6" width="0.6" maxSpeed="2.0" guiShape="delivery"/>
    <route id="robot_route" edges="street"/>

    <person id="west0" depart="0" departPos="14"><walk edges="street" arrivalPos="8"/><walk edges="street" arrivalPos="2"/><walk edges="street" arrivalPos="1"/></person>
    <person id="west1" depart="0" departPos="22"><walk edges="street" arrivalPos="16"/><walk edges="street" arrivalPos="10"/><walk edges="street" arrivalPos="4"/><walk edges="street" arrivalPos="1"/></person>
    <person id="west2" depart="0" departPos="30"><walk edges="street" arrivalPos="24"/><walk edges="street" arrivalPos="18"/><walk edges="street" arrivalPos="12"/><walk edges="street" arrivalPos="6"/><walk edges="street" arrivalPos="1"/></person>
    <person id="west3" depart="0" departPos="38"><walk edges="street" arrivalPos="32"/><walk edges="street" arrivalPos="26"/><walk edges="street" arrivalPos="20"/><walk edges="street" arrivalPos="14"/><walk edges="street" arrivalPos="8"/><walk edges="street" arrivalPos="2"/><walk edges="street" arrivalPos="1"/></person>
    <person id="west4" depart="6" departPos="39"><walk edges="street" arrivalPos="33"/><walk edges="street" arrivalPos="27"/><walk edges="street" arrivalPos="21"/><walk edges="street" arrivalPos="15"/><walk edges="street" arrivalPos="9"/><walk edges="street" arrivalPos="3"/><walk edges="street" arrivalPos="1"/></person>
    <person id="west5" depart="12" departPos="39"><walk edges="street" arrivalPos="33"/><walk edges="street" arrivalPos="27"/><walk edges="street" arrivalPos="21"/><walk edges="street" arrivalPos="15"/><walk edges="street" arrivalPos="9"/><walk edges="street" arrivalPos="3"/><walk edges="street" arrivalPos="1"/></person>
</routes>
