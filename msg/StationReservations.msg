# Every station of the site and who holds it, published (latched) on each change.
Header header
leela_docking/StationReservation[] stations
