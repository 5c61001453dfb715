<?xml version="1.0"?>
<robot name="broken_syntax">
  <link name="base"/>
  <link name="upper">
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
  </joint>
</robot>
