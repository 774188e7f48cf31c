<?xml version="1.0" encoding="UTF-8"?>
<!-- One 12 m wide lane shared by pedestrians and the delivery robot (vClass delivery), centred on
     y = 0, so it spans y in [-6, 6]. Because the lane allows both, SUMO's striping model treats the
     robot vehicle standing on it as an obstacle for the pedestrians. -->
<edges>
    <edge id="street" from="west" to="east" numLanes="1" speed="3.0" width="12.0"
          spreadType="center" allow="pedestrian delivery"/>
</edges>
