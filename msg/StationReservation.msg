# One station's reservation state (nodes/station_manager's reservations topic).
string station
string robot                  # the robot holding it; "" = free
time expires                  # when the lease lapses without a renew (zero when free)
bool enabled
string disabled_reason
