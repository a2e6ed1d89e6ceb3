<?xml version="1.0" encoding="UTF-8"?>
<!--
    opgd-speedway.xml: a track of the opgd-torcs project, in TORCS's track format
    (version 4 segments), so the embedded simulator needs no TORCS install.
    Flat; main track 12 m, 5 m of grass each side, walls beyond.
    Written for this project; MIT OR Apache-2.0.
-->
<params name="OPGD Speedway" type="trackdef" mode="mw">
  <section name="Header">
    <attstr name="name" val="OPGD Speedway"/>
    <attstr name="category" val="road"/>
    <attnum name="version" val="4"/>
    <attstr name="author" val="opgd-torcs"/>
    <attstr name="description" val="Road course: a chicane, four lefts of 60 to 120 m radius, long straights"/>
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
      <section name="start straight">
        <attstr name="type" val="str"/>
        <attnum name="lg" unit="m" val="150"/>
      </section>
      <section name="chicane in">
        <attstr name="type" val="rgt"/>
        <attnum name="radius" unit="m" val="60"/>
        <attnum name="arc" unit="deg" val="30"/>
      </section>
      <section name="chicane middle">
        <attstr name="type" val="lft"/>
        <attnum name="radius" unit="m" val="60"/>
        <attnum name="arc" unit="deg" val="60"/>
      </section>
      <section name="chicane out">
        <attstr name="type" val="rgt"/>
        <attnum name="radius" unit="m" val="60"/>
        <attnum name="arc" unit="deg" val="30"/>
      </section>
      <section name="back stretch">
        <attstr name="type" val="str"/>
        <attnum name="lg" unit="m" val="150"/>
      </section>
      <section name="turn 1">
        <attstr name="type" val="lft"/>
        <attnum name="radius" unit="m" val="120"/>
        <attnum name="arc" unit="deg" val="90"/>
      </section>
      <section name="east straight">
        <attstr name="type" val="str"/>
        <attnum name="lg" unit="m" val="300"/>
      </section>
      <section name="turn 2">
        <attstr name="type" val="lft"/>
        <attnum name="radius" unit="m" val="80"/>
        <attnum name="arc" unit="deg" val="90"/>
      </section>
      <section name="north straight">
        <attstr name="type" val="str"/>
        <attnum name="lg" unit="m" val="800"/>
      </section>
      <section name="turn 3">
        <attstr name="type" val="lft"/>
        <attnum name="radius" unit="m" val="60"/>
        <attnum name="arc" unit="deg" val="90"/>
      </section>
      <section name="west straight">
        <attstr name="type" val="str"/>
        <attnum name="lg" unit="m" val="340"/>
      </section>
      <section name="turn 4">
        <attstr name="type" val="lft"/>
        <attnum name="radius" unit="m" val="100"/>
        <attnum name="arc" unit="deg" val="90"/>
      </section>
      <section name="finish straight">
        <attstr name="type" val="str"/>
        <attnum name="lg" unit="m" val="300"/>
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
