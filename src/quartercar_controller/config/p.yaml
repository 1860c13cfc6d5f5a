# P controller (report §4.2.1.1): kp 2044 N/m.
# "/**" applies to any node name, so this file also serves a renamed node (-r __node:=pid2).
/**:
  ros__parameters:
    kp: 2044.0
    ki: 0.0
    kd: 0.0
