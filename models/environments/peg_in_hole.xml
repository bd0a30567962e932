<mujoco model="peg_in_hole">
  <!-- Imaida & Senda Sec. 5 (Figs 13-19): a rigid wall whose surface faces -y; the operator
       pushes the peg (the 74 mm aluminium disk on the slave tip, tool "peg_disk") against it in
       +y, traces it toward -x and inserts the peg into a 74 mm gap centred at x = -0.3 m; the task
       ends when the peg reaches the bottom of the hole. Frame: the slave base frame. Surface at
       y = 0.45 m, hole depth 0.05 m and the wall's x extent are chosen (see README.md); the
       opening is 74 mm + 0.5 mm clearance (a zero-clearance fit jams in a rigid-body simulator).
       Geometry is recomputed from teleop_sim.environments.PegInHole; these are its defaults. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="peg_in_hole">
      <site size="0.005" rgba="1 0 0 1" group="4"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom contype="0" conaffinity="1" group="3" density="0" priority="1" condim="3"
          friction="0.3 0.005 0.0001" solref="0.002 1" solimp="0.99 0.999 0.001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="peg_in_hole" childclass="peg_in_hole">
      <site name="hole_entry" pos="-0.3 0.45 0"/>
      <site name="hole_bottom" pos="-0.3 0.5 0"/>
      <geom name="wall_left_visual" class="visual" type="box" size="0.156375 0.035 0.03" pos="-0.493625 0.485 0" rgba="0.6 0.55 0.5 1"/>
      <geom name="wall_left_collision" class="collision" type="box" size="0.156375 0.035 0.03" pos="-0.493625 0.485 0"/>
      <geom name="wall_right_visual" class="visual" type="box" size="0.306375 0.035 0.03" pos="0.043625 0.485 0" rgba="0.6 0.55 0.5 1"/>
      <geom name="wall_right_collision" class="collision" type="box" size="0.306375 0.035 0.03" pos="0.043625 0.485 0"/>
      <geom name="hole_bottom_visual" class="visual" type="box" size="0.03725 0.01 0.03" pos="-0.3 0.51 0" rgba="0.5 0.45 0.4 1"/>
      <geom name="hole_bottom_collision" class="collision" type="box" size="0.03725 0.01 0.03" pos="-0.3 0.51 0"/>
    </body>
  </worldbody>
</mujoco>
