<mujoco model="grasped_object">
  <!-- An object rigidly held by the slave (Yokokohji & Yoshikawa eq. (3), objects 1-3 of
       Sec. IV; Imaida & Senda eq. (4), "mass hold" and "elastic wall" cases of Table 4):
       f_s = m_w x_s'' + b_w x_s' + c_w (x_s - x_0). The mass m_w is this body, welded to the
       slave's tool body as a point mass at the tool point (no rotational inertia, as in the
       papers' 1-DOF models); the spring-damper -b_w v - c_w (x - x_0) is computed each tick in
       Python (teleop_sim.environments.GraspedObjectRuntime) and applied through
       data.xfrc_applied on this body, so it holds both ways (it pulls back too).
       Defaults: Yokokohji object 2 (m_w = 3 kg, b_w = 1 N s/m, c_w = 50 N/m), the object of
       their simulation, Sec. VI-D. Frame: the tool body's frame. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="grasped_object">
      <site size="0.005" rgba="1 0 0 1" group="4"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="grasped_object" childclass="grasped_object">
      <inertial pos="0 0 0" mass="3" diaginertia="0 0 0"/>
      <geom name="object_visual" class="visual" type="box" size="0.03 0.03 0.03" rgba="0.75 0.35 0.3 0.6"/>
      <site name="grip"/>
    </body>
  </worldbody>
</mujoco>
