<?xml version="1.0"?>
<!-- Lets Drake's parser resolve package://pile_drake/... to this folder. -->
<package format="2">
  <name>pile_drake</name>
  <version>0.1.0</version>
  <description>Robot and scene descriptions of pile_drake: iiwa14 with primitive geometry, pusher tool, table, cutting board.</description>
  <maintainer email="pile-drake@example.com">pile_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
