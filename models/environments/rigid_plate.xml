<mujoco model="rigid_plate">
  <!-- Aluminium plate clamped to the table (Yokokohji & Yoshikawa Sec. VII-B, task 2): a fixed
       body with the stiffest contact MuJoCo integrates stably (solref time constant 2 ms, which
       MuJoCo raises to 2 timesteps if the step is longer; impedance 0.99-0.999). Aluminium
       slave tip on aluminium plate: "hard contact". Frame: origin at the centre of the contact
       surface, outward normal along -x (the arm pushes in +x). Parameters are set per scenario
       through teleop_sim.environments.RigidPlate. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="rigid_plate">
      <site size="0.005" rgba="1 0 0 1" group="4"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom contype="0" conaffinity="1" group="3" density="0" priority="1" condim="3"
          friction="1 0.005 0.0001" solref="0.002 1" solimp="0.99 0.999 0.001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="rigid_plate" childclass="rigid_plate">
      <site name="surface"/>
      <geom name="plate_visual" class="visual" type="box" size="0.005 0.05 0.05" pos="0.005 0 0" rgba="0.77 0.78 0.8 1"/>
      <geom name="plate_collision" class="collision" type="box" size="0.005 0.05 0.05" pos="0.005 0 0"/>
      <geom name="clamp_visual" class="visual" type="box" size="0.015 0.06 0.01" pos="0.015 0 -0.06" rgba="0.25 0.25 0.3 1"/>
    </body>
  </worldbody>
</mujoco>
