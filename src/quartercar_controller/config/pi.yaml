# PI controller (report §4.2.1.2): kp 2044 N/m, ki 29116 N/(m s).
# "/**" applies to any node name, so this file also serves a renamed node (-r __node:=pid2).
/**:
  ros__parameters:
    kp: 2044.0
    ki: 29116.0
    kd: 0.0
