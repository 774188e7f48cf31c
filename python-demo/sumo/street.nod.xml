<?xml version="1.0" encoding="UTF-8"?>
<!-- A 40 m shared street (see street.edg.xml). netconvert builds street.net.xml from this at run time. -->
<nodes>
    <node id="west" x="0.0" y="0.0" type="dead_end"/>
    <node id="east" x="40.0" y="0.0" type="dead_end"/>
</nodes>
