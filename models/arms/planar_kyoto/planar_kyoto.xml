<mujoco model="planar_kyoto">
  <!-- Imaida & Senda's 3-DOF planar arm (harmonic-drive joints with torque servo actuators,
       Sec. 4.1): total reach 0.7 m, shoulder inertia 1.27 kg m^2 with elbow and wrist fixed
       straight, joint friction 0.05 N m on every joint. The 1-DOF experiment (Sec. 4) uses the
       shoulder only (lock = ["elbow", "wrist"]); the 2-DOF peg-in-hole task (Sec. 5) uses
       shoulder and elbow (lock = ["wrist"]). The slave's 74 mm aluminium peg is the tool
       "peg_disk" (load_arm_spec(..., tool="peg_disk")). -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="planar_kyoto">
      <!-- frictionloss is a soft constraint; this solref/solimp makes it stick (creep below the
           threshold ~400x smaller than with the defaults) and stop within ~5 ms -->
      <joint type="hinge" axis="0 0 1" damping="0" armature="0" frictionloss="0.05"
        solreffriction="0.005 1" solimpfriction="0.999 0.999 0.001 0.5 2"/>
      <site size="0.005" rgba="1 0 0 1" group="4"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="0" group="3" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="planar_kyoto">
      <geom name="base_visual" class="visual" type="cylinder" size="0.08 0.05" pos="0 0 -0.07" rgba="0.3 0.3 0.3 1"/>
      <body name="link1">
        <joint name="shoulder"/>
        <!-- Izz closes the 1.27 kg m^2 budget; masses and centres of mass are chosen -->
        <inertial pos="0.25 0 0" mass="4.0" diaginertia="0.05 0.0931 0.0931"/>
        <geom name="link1_visual" class="visual" type="capsule" fromto="0 0 0 0.35 0 0" size="0.03" rgba="0.3 0.6 0.3 1"/>
        <geom name="link1_collision" class="collision" type="capsule" fromto="0 0 0 0.35 0 0" size="0.03"/>
        <body name="link2" pos="0.35 0 0">
          <joint name="elbow"/>
          <inertial pos="0.18 0 0" mass="2.5" diaginertia="0.003 0.013 0.013"/>
          <geom name="link2_visual" class="visual" type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" rgba="0.3 0.7 0.4 1"/>
          <geom name="link2_collision" class="collision" type="capsule" fromto="0 0 0 0.25 0 0" size="0.025"/>
          <body name="link3" pos="0.25 0 0">
            <joint name="wrist"/>
            <inertial pos="0.05 0 0" mass="0.5" diaginertia="0.0002 0.0004 0.0004"/>
            <geom name="link3_visual" class="visual" type="capsule" fromto="0 0 0 0.1 0 0" size="0.02" rgba="0.3 0.8 0.5 1"/>
            <geom name="link3_collision" class="collision" type="capsule" fromto="0 0 0 0.1 0 0" size="0.02"/>
            <site name="tip" pos="0.1 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_motor" joint="shoulder" gear="1"/>
    <motor name="elbow_motor" joint="elbow" gear="1"/>
    <motor name="wrist_motor" joint="wrist" gear="1"/>
  </actuator>
</mujoco>
