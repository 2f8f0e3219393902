<?xml version="1.0" encoding="utf-8"?>
<!-- A cabinet on a 10 cm plinth with one drawer on a slide joint. The root frame sits on the table top under the cabinet's
     centre, its -x axis out of the drawer's front. Body "drawer" (the template's anchor once prefixed:
     "cabinet_drawer") has its origin at the middle of the drawer's front face; its slide joint opens
     the drawer along -x (qpos = opening, m, 0 closed). The handle is a vertical bar 7 cm in front of the
     face, grasped from the front with the fingers closing along y. -->
<mujoco model="drawer">
  <asset>
    <material name="cabinet_mat" rgba="0.6 0.45 0.3 1" specular="0.2" shininess="0.2"/>
    <material name="drawer_mat" rgba="0.8 0.7 0.5 1" specular="0.2" shininess="0.2"/>
    <material name="handle_mat" rgba="0.2 0.2 0.22 1" specular="0.6" shininess="0.5"/>
  </asset>
  <worldbody>
    <body>
      <body name="object">
        <geom name="plinth" type="box" size="0.09 0.11 0.05" pos="0 0 0.05" group="0" material="cabinet_mat"/>
        <geom name="floor" type="box" size="0.09 0.11 0.01" pos="0 0 0.11" group="0" material="cabinet_mat"/>
        <geom name="roof" type="box" size="0.09 0.11 0.01" pos="0 0 0.25" group="0" material="cabinet_mat"/>
        <geom name="left" type="box" size="0.09 0.01 0.06" pos="0 0.1 0.18" group="0" material="cabinet_mat"/>
        <geom name="right" type="box" size="0.09 0.01 0.06" pos="0 -0.1 0.18" group="0" material="cabinet_mat"/>
        <geom name="back" type="box" size="0.01 0.09 0.06" pos="0.08 0 0.18" group="0" material="cabinet_mat"/>
        <body name="drawer" pos="-0.09 0 0.18">
          <inertial pos="0.07 0 0" mass="0.3" diaginertia="0.002 0.002 0.002"/>
          <joint name="slide" type="slide" pos="0 0 0" axis="-1 0 0" range="0 0.14" limited="true" damping="2" frictionloss="0.3" armature="0.01"/>
          <geom name="front" type="box" size="0.006 0.1 0.06" pos="-0.008 0 0" group="0" material="drawer_mat"/>
          <geom name="tray_floor" type="box" size="0.07 0.085 0.004" pos="0.08 0 -0.045" group="0" material="drawer_mat"/>
          <geom name="stem_top" type="cylinder" size="0.006 0.03" pos="-0.044 0 0.035" quat="0.7071068 0 0.7071068 0" group="0" material="handle_mat"/>
          <geom name="stem_bottom" type="cylinder" size="0.006 0.03" pos="-0.044 0 -0.035" quat="0.7071068 0 0.7071068 0" group="0" material="handle_mat"/>
          <geom name="handle" type="cylinder" size="0.009 0.045" pos="-0.074 0 0" group="0" material="handle_mat" friction="1.5 0.005 0.0001"/>
          <site name="grasp_point" pos="-0.074 0 0" size="0.005" rgba="0 1 0 0"/>
        </body>
      </body>
      <site name="bottom_site" pos="0 0 0" rgba="0 0 0 0" size="0.005"/>
      <site name="top_site" pos="0 0 0.26" rgba="0 0 0 0" size="0.005"/>
      <site name="horizontal_radius_site" pos="0.12 0.12 0" rgba="0 0 0 0" size="0.005"/>
    </body>
  </worldbody>
</mujoco>
