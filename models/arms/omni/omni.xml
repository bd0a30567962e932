<mujoco model="omni">
  <!-- SensAble Phantom Omni, the three actuated axes: base yaw, shoulder and elbow (the
       passive stylus gimbal is omitted). Delgado et al. (Sensors 2016, Sec. 4) identify the base
       axis alone (shoulder, elbow and stylus blocked: lock = ["shoulder", "elbow"]) as
       G(s) = 1/(s(Ms + B)), M = 0.00118, B = 0.0199 in machine units, treated here as SI. Their
       input dead zone (static friction) is joint frictionloss, set by the alias "deadzone".
       At q = 0 the upper arm points along +x and the forearm straight down (-z). -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="omni">
      <!-- frictionloss is a soft constraint; this solref/solimp makes it stick (creep below the
           threshold ~400x smaller than with the defaults) and stop within ~5 ms -->
      <joint type="hinge" damping="0.0199" armature="0" frictionloss="0.01"
        solreffriction="0.005 1" solimpfriction="0.999 0.999 0.001 0.5 2"/>
      <site size="0.003" rgba="1 0 0 1" group="4"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="0" group="3" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="omni">
      <geom name="base_visual" class="visual" type="cylinder" size="0.07 0.01" pos="0 0 -0.01" rgba="0.2 0.2 0.2 1"/>
      <body name="turret">
        <joint name="base_yaw" axis="0 0 1"/>
        <!-- Izz closes M = 0.00118 about the base axis at q = 0 (with the arm links below) -->
        <inertial pos="0 0 0.05" mass="0.2" diaginertia="0.0003 0.0003 0.000298125"/>
        <geom name="turret_visual" class="visual" type="cylinder" size="0.035 0.05" pos="0 0 0.05" rgba="0.5 0.5 0.55 1"/>
        <body name="upper_arm" pos="0 0 0.1">
          <joint name="shoulder" axis="0 -1 0"/>
          <inertial pos="0.0675 0 0" mass="0.04" diaginertia="0.000001 0.00006075 0.00006075"/>
          <geom name="upper_arm_visual" class="visual" type="capsule" fromto="0 0 0 0.135 0 0" size="0.008" rgba="0.7 0.7 0.75 1"/>
          <geom name="upper_arm_collision" class="collision" type="capsule" fromto="0 0 0 0.135 0 0" size="0.008"/>
          <body name="forearm" pos="0.135 0 0">
            <joint name="elbow" axis="0 -1 0"/>
            <inertial pos="0 0 -0.0675" mass="0.035" diaginertia="0.0000531563 0.0000531563 0.000001"/>
            <geom name="forearm_visual" class="visual" type="capsule" fromto="0 0 0 0 0 -0.135" size="0.006" rgba="0.7 0.7 0.75 1"/>
            <geom name="forearm_collision" class="collision" type="capsule" fromto="0 0 0 0 0 -0.135" size="0.006"/>
            <site name="tip" pos="0 0 -0.135"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="base_yaw_motor" joint="base_yaw" gear="1"/>
    <motor name="shoulder_motor" joint="shoulder" gear="1"/>
    <motor name="elbow_motor" joint="elbow" gear="1"/>
  </actuator>
</mujoco>
