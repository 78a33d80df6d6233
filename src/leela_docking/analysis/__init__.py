"""Accuracy and range analysis of the camera marker detector (SPEC 6: thesis Table 6.3, Figs 6.7,
6.8 and 6.10 reproduced on rendered images, or on recorded images with known poses).

Modules, from pure to heavy:

- ``thesis``:   the thesis' own measurements (Alvar and AprilTag), for comparison.
- ``stats``:    errors, summary statistics, threshold search (numpy only).
- ``scene``:    camera poses in front of a station, scaled stations (numpy only).
- ``recorded``: the folder format of recorded images with known poses (images read with cv2).
- ``sweeps``:   the measurements: render with sim/render, detect with camera/detector.py
                (imports cv2).
- ``report``:   CSV and Markdown tables (pure) and the plots (matplotlib, Agg, imported there).
- ``accuracy``: the command line: ``python3 -m leela_docking.analysis.accuracy --help``.

Also: ``trajectories`` (the docking paths of a simulation run) and ``soak`` (bench/soak's
per-node memory and fd samples, growth, deaths and RESULT line; /proc read, no ROS), and
``doc_figures`` (the docs' measured figures written from the benches' saved output in
docs/results/).

Nothing here imports rospy.
"""
