# Report §4.5 "Changing Tires and Stiffness" as a sweep: the ramp-step-ramp road, P/PI/PID with the
# report's gains, before and after the tire change. The report is ambiguous: its text changes the tire
# only (Mu +40 kg, kt -10000 N/m, ct +100 N s/m), its table also prints ks = 1800 N/m. Both readings run;
# with ks = 1800 the PI and PID loops are closed-loop unstable and their runs stop as "diverged".
# The same parameter sets as `quartercar study` (quartercar_scenario/study.py, SECTION_45).
name: section_4_5
description: >
  Report §4.5: ramp-step-ramp road, old (Table 1) vs new parameters under the text's reading
  (tire change, ks kept at 18000 N/m) and the table's (ks 1800 N/m as well).
profile: ramp-step-ramp
controllers: [p, pi, pid]
# 20 s: the slowest unstable loop (PID, ks 1800) needs ~10 s to reach the divergence limit.
duration: 20.0
cases:
  - name: old (Table 1)
    set: {}
  - name: new, text reading (ks 18000)
    set: {unsprung_mass: 90.0, tire_stiffness: 170000.0, tire_damping: 900.0}
  - name: new, table reading (ks 1800)
    set: {unsprung_mass: 90.0, tire_stiffness: 170000.0, tire_damping: 900.0, suspension_stiffness: 1800.0}
plot:
  x: case
  metrics: [rise_time_s, settling_time_s, overshoot_pct, peak_body_displacement_m]
