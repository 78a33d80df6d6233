# The thesis' own docking behaviour, loaded over config/docking.yaml by the launch arg
# thesis_behaviour:=true (and by bench/guidance_table's "thesis" rows): no blind legs, no
# re-acquire turn, no retries, a steady search turn. Together with guidance:=2a it is the system
# the thesis measured.
blind_time: 0.0                # s: MARKERS_LOST markers_lost_timeout after the last marker
blind_distance: 0.0            # m
reacquire_timeout: 0.0         # s: no re-acquire turn
max_retries: 0                 # no re-approach: a misaligned arrival mates and may end MATING_TIMEOUT
search_pause: 0.0              # s: the search turns without pausing
min_wheel_speed: 0.0           # m/s: no floor under the wheels' speeds (the thesis turned at 0.15 rad/s)
