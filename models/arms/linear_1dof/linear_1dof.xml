<mujoco model="linear_1dof">
  <!-- A slide-joint mass-damper rig for the papers' 1-DOF simulations (Imaida & Senda Sec. 3,
       Yokokohji & Yoshikawa Sec. VI-D, Delgado et al. linear models). Mass and damping are set
       per scenario through `params = { mass = ..., damping = ... }`. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="linear_1dof">
      <!-- frictionloss is a soft constraint; this solref/solimp makes it stick (as the other
           arms do: creep below the threshold ~400x smaller than with the defaults) -->
      <joint damping="0" armature="0" frictionloss="0"
        solreffriction="0.005 1" solimpfriction="0.999 0.999 0.001 0.5 2"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="0" group="3" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="linear_1dof">
      <geom name="rail" class="visual" type="box" size="0.5 0.01 0.005" pos="0 0 -0.03" rgba="0.5 0.5 0.5 1"/>
      <body name="carriage">
        <joint name="x" type="slide" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="1.0" diaginertia="0.001 0.001 0.001"/>
        <geom name="carriage_visual" class="visual" type="box" size="0.03 0.03 0.02" rgba="0.2 0.4 0.8 1"/>
        <geom name="carriage_collision" class="collision" type="box" size="0.03 0.03 0.02"/>
        <site name="tip" pos="0.03 0 0" size="0.005"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="x_motor" joint="x" gear="1"/>
  </actuator>
</mujoco>
