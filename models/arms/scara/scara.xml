<mujoco model="scara">
  <!-- Yokokohji & Yoshikawa's "RATSU-WAN" SCARA-type planar arm (IEEE Trans. Robot. Autom.
       1994, Sec. VII-A): direct-drive joints, link1 = 0.25 m, link2 = 0.3 m. Link 2 is chosen
       so that its moment of inertia about the elbow equals the identified equivalent tip mass
       6.04 kg times l2^2 = 0.5436 kg m^2. The free wrist (joint 3) is omitted: its mass is
       part of link 2. Yokokohji's experiments lock the shoulder (lock = ["shoulder"]). -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="scara">
      <!-- frictionloss is a soft constraint; this solref/solimp makes it stick (creep below the
           threshold ~400x smaller than with the defaults) and stop within ~5 ms -->
      <joint type="hinge" axis="0 0 1" damping="0" armature="0" frictionloss="0"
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
    <body name="base" childclass="scara">
      <geom name="base_visual" class="visual" type="cylinder" size="0.08 0.05" pos="0 0 -0.07" rgba="0.3 0.3 0.3 1"/>
      <body name="link1">
        <joint name="shoulder"/>
        <!-- chosen: link + elbow motor stator (not identified in the paper) -->
        <inertial pos="0.2 0 0" mass="8.0" diaginertia="0.06 0.06 0.1"/>
        <geom name="link1_visual" class="visual" type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" rgba="0.8 0.5 0.2 1"/>
        <geom name="link1_collision" class="collision" type="capsule" fromto="0 0 0 0.25 0 0" size="0.025"/>
        <body name="link2" pos="0.25 0 0">
          <joint name="elbow"/>
          <!-- Izz + m lc^2 = 0.1124 + 5.5 * 0.28^2 = 0.5436 kg m^2 = 6.04 kg * (0.3 m)^2 -->
          <inertial pos="0.28 0 0" mass="5.5" diaginertia="0.01 0.1124 0.1124"/>
          <geom name="link2_visual" class="visual" type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" rgba="0.8 0.6 0.3 1"/>
          <geom name="link2_collision" class="collision" type="capsule" fromto="0 0 0 0.3 0 0" size="0.015"/>
          <site name="tip" pos="0.3 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_motor" joint="shoulder" gear="1"/>
    <motor name="elbow_motor" joint="elbow" gear="1"/>
  </actuator>
</mujoco>
