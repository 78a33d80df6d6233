# Parameters of dock_connector (private namespace). Units in the comments.
# Every name is checked at start-up: a misspelt or out-of-range one stops the node with its name.
# (diagnostic_period, s, is diagnostic_updater's own private parameter and is accepted too.)
# The protocol itself (thesis 7.3.1) is fixed: request [0x05, 2, Cmd, CS], response
# [0x05, 6, DockStatus, Uhigh, Ulow, Ihigh, Ilow, CS], CS = (~sum of the other bytes) & 0xFF.
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

port: /dev/usbDock             # serial device: the udev symlink of the CP2102 BR_DOCK_01
                               #   (thesis 7.5)
baud: 115200                   # bit/s (the thesis does not give it; the firmware must match)
slow_rate: 1.0                 # Hz, polling while not docking; also the heartbeat while no
                               #   frame is fresh (dock_endstop False, battery_state
                               #   present=False)
fast_rate: 20.0                # Hz, polling while docking_state is DOCKING_STATION (2) or
                               #   MATING (3)
silence_timeout: 2.5           # s without a valid answer -> endstop False (no contact),
                               #   battery not present (values stale); must exceed one slow
                               #   period, 1/slow_rate
reconnect_interval: 2.0        # s between attempts to (re)open a missing or failed port
charging_current_threshold: 0.1 # A, contact and more current than this -> BatteryState
                                #   CHARGING
warn_throttle: 5.0             # s, at most one warning of a kind (bad frames, open errors)
                               #   per period
design_capacity: 7.2           # Ah, the 12 V 7.2 Ah lead-acid battery (SPEC 1;
                               #   BatteryState.design_capacity)
battery_frame: base_link       # frame_id of battery_state (sensor_msgs/BatteryState)
# ADC scaling of the raw 10-bit readings (0..1023):
#   battery V = raw * adc_reference / adc_counts * divider_ratio
#   battery A = (raw * adc_reference / adc_counts - current_zero_offset) / current_sensitivity
#   (+ = into the battery; a negative sensitivity flips a sensor mounted the other way round)
adc_reference: 5.0             # V, ADC reference voltage
adc_counts: 1024               # 1, counts per adc_reference (AVR: ADC = Vin * 1024 / Vref)
divider_ratio: 4.0             # 1, (R1 + R2) / R2 of the battery voltage divider: 20 V full
                               #   scale
current_sensitivity: 0.185     # V/A, current sensor output slope (ACS712-05B)
current_zero_offset: 2.5       # V, current sensor output at 0 A
