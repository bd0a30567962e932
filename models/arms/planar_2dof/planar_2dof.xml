<mujoco model="planar_2dof">
  <!-- Do & Namerikawa's direct-drive 2-link planar arm (Int. J. Adv. Mechatronic Systems 2010,
       Sec. 6). Masses and inertias are chosen so that M(q) equals the paper's identified matrix
       [[M1 + 2R cos q2, M2 + R cos q2], [M2 + R cos q2, M2]] exactly; see README.md. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="planar_2dof">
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
    <body name="base" childclass="planar_2dof">
      <geom name="base_visual" class="visual" type="cylinder" size="0.06 0.04" pos="0 0 -0.06" rgba="0.3 0.3 0.3 1"/>
      <body name="link1">
        <joint name="shoulder"/>
        <!-- identified only: Izz + m lc^2 = M1 - M2 - m2 l1^2 = 0.2915 kg m^2 -->
        <inertial pos="0.18 0 0" mass="6.0" diaginertia="0.05 0.05 0.0971"/>
        <geom name="link1_visual" class="visual" type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" rgba="0.2 0.4 0.8 1"/>
        <geom name="link1_collision" class="collision" type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
        <body name="link2" pos="0.2 0 0">
          <joint name="elbow"/>
          <!-- M2 = Izz + m lc^2 = 0.0291, R = m l1 lc = 0.0227 -->
          <inertial pos="0.1 0 0" mass="1.135" diaginertia="0.001 0.01775 0.01775"/>
          <geom name="link2_visual" class="visual" type="capsule" fromto="0 0 0 0.2 0 0" size="0.015" rgba="0.2 0.6 0.8 1"/>
          <geom name="link2_collision" class="collision" type="capsule" fromto="0 0 0 0.2 0 0" size="0.015"/>
          <site name="tip" pos="0.2 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_motor" joint="shoulder" gear="1"/>
    <motor name="elbow_motor" joint="elbow" gear="1"/>
  </actuator>
</mujoco>
