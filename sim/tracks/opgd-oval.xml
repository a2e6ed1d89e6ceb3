<?xml version="1.0" encoding="UTF-8"?>
<!--
    opgd-oval.xml: a track of the opgd-torcs project, in TORCS's track format
    (version 4 segments), so the embedded simulator needs no TORCS install.
    Flat; main track 12 m, 5 m of grass each side, walls beyond.
    Written for this project; MIT OR Apache-2.0.
-->
<params name="OPGD Oval" type="trackdef" mode="mw">
  <section name="Header">
    <attstr name="name" val="OPGD Oval"/>
    <attstr name="category" val="oval"/>
    <attnum name="version" val="4"/>
    <attstr name="author" val="opgd-torcs"/>
    <attstr name="description" val="Two 500 m straights, two 180 degree lefts of 120 m radius"/>
  </section>
  <section name="Main Track">
    <attnum name="width" unit="m" val="12.0"/>
    <attstr name="surface" val="opgd-asphalt"/>
    <attnum name="profil steps length" unit="m" val="10"/>
    <section name="Left Side">
      <attnum name="width" unit="m" val="5.0"/>
      <attstr name="surface" val="opgd-grass"/>
    </section>
    <section name="Right Side">
      <attnum name="width" unit="m" val="5.0"/>
      <attstr name="surface" val="opgd-grass"/>
    </section>
    <section name="Track Segments">
      <section name="front straight">
        <attstr name="type" val="str"/>
        <attnum name="lg" unit="m" val="500"/>
      </section>
      <section name="turn 1">
        <attstr name="type" val="lft"/>
        <attnum name="radius" unit="m" val="120"/>
        <attnum name="arc" unit="deg" val="180"/>
      </section>
      <section name="back straight">
        <attstr name="type" val="str"/>
        <attnum name="lg" unit="m" val="500"/>
      </section>
      <section name="turn 2">
        <attstr name="type" val="lft"/>
        <attnum name="radius" unit="m" val="120"/>
        <attnum name="arc" unit="deg" val="180"/>
      </section>
    </section>
  </section>
  <section name="Surfaces">
    <section name="opgd-asphalt">
      <attnum name="friction" val="1.2"/>
      <attnum name="rolling resistance" val="0.001"/>
    </section>
    <section name="opgd-grass">
      <attnum name="friction" val="0.4"/>
      <attnum name="rolling resistance" val="0.01"/>
    </section>
  </section>
</params>
