<?xml version="1.0" encoding="utf-8"?>
<!-- Quarter-turn ball valve: a pipe body fixed on the table and a lever handle on a vertical hinge.
     The root frame sits on the table top at the valve axis; the handle frame (body "handle") sits on
     the hinge axis at the lever's height, its x axis along the lever. Handle angle 0 = lever along
     the pipe (open); +90 deg about z = closed. -->
<mujoco model="ball_valve">
  <asset>
    <material name="valve_body_mat" rgba="0.55 0.57 0.6 1" specular="0.6" shininess="0.5"/>
    <material name="valve_handle_mat" rgba="0.85 0.12 0.1 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body>
      <body name="object">
        <geom name="foot" type="box" size="0.035 0.035 0.02" pos="0 0 0.02" group="0" material="valve_body_mat" friction="1 0.005 0.0001"/>
        <geom name="pipe" type="cylinder" size="0.028 0.06" pos="0 0 0.055" quat="0.7071068 0 0.7071068 0" group="0" material="valve_body_mat"/>
        <geom name="flange_a" type="cylinder" size="0.036 0.006" pos="0.06 0 0.055" quat="0.7071068 0 0.7071068 0" group="0" material="valve_body_mat"/>
        <geom name="flange_b" type="cylinder" size="0.036 0.006" pos="-0.06 0 0.055" quat="0.7071068 0 0.7071068 0" group="0" material="valve_body_mat"/>
        <geom name="ball_housing" type="sphere" size="0.04" pos="0 0 0.055" group="0" material="valve_body_mat"/>
        <geom name="stem" type="cylinder" size="0.008 0.014" pos="0 0 0.104" group="0" material="valve_body_mat"/>
        <body name="handle" pos="0 0 0.125">
          <inertial pos="0.05 0 0" mass="0.15" diaginertia="0.0003 0.0003 0.00005"/>
          <joint name="hinge" type="hinge" pos="0 0 0" axis="0 0 1" range="0 1.75" limited="true" damping="0.4" frictionloss="0.15" armature="0.002"/>
          <geom name="hub" type="cylinder" size="0.017 0.009" pos="0 0 0" group="0" material="valve_handle_mat" friction="1 0.005 0.0001"/>
          <geom name="lever" type="box" size="0.065 0.011 0.008" pos="0.06 0 0" group="0" material="valve_handle_mat" friction="1.2 0.005 0.0001"/>
          <geom name="grip" type="box" size="0.03 0.013 0.01" pos="0.1 0 0" group="0" material="valve_handle_mat" friction="1.2 0.005 0.0001"/>
          <site name="handle_tip" pos="0.125 0 0" size="0.005" rgba="0 0 1 0"/>
          <site name="grasp_point" pos="0.1 0 0" size="0.005" rgba="0 1 0 0"/>
        </body>
      </body>
      <site name="bottom_site" pos="0 0 0" rgba="0 0 0 0" size="0.005"/>
      <site name="top_site" pos="0 0 0.135" rgba="0 0 0 0" size="0.005"/>
      <site name="horizontal_radius_site" pos="0.13 0 0" rgba="0 0 0 0" size="0.005"/>
    </body>
  </worldbody>
</mujoco>
