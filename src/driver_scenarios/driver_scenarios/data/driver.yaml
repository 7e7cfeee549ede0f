# Path-following driver (docs/courses.md): pure pursuit (Coulter 1992, CMU-RI-TR-92-01) with a
# speed-dependent look-ahead L_d = max(min_lookahead, preview_time * v).
preview_time: {value: 0.5, unit: s, source: "assumption: within the 0.5-1.5 s preview of human drivers (Macadam 2003, Vehicle System Dynamics 40); the shortest there, tuned so ISO 3888-1 at 60 km/h on dry road hits no cone"}
min_lookahead: {value: 4.0, unit: m, source: "assumption: about one and a half wheelbases, keeps the loop stable at walking speed"}
max_steer: {value: 0.6, unit: rad, source: "assumption: road-wheel lock of a mid-size car (~35 deg)"}
