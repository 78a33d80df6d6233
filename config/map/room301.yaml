# Map of room301 for map_server (thesis 5.1.3: yaml + pgm), drawn by
# `python3 -m leela_docking.core.room --write-map` from the simulated room (config/rooms.yaml:
# walls x -0.34..3.66, y -2.5..1.5 m) and the stations' bodies
# (config/stations.yaml); on the real robot replace it with a map made in the room (gmapping).
image: room301.pgm
resolution: 0.05          # m per pixel
origin: [-0.64, -2.80, 0.0]  # m, m, rad: the lower-left pixel in the map frame
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
