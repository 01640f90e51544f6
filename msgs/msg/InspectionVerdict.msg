uint8 PASS=0
uint8 FAIL=1
uint8 UNCERTAIN=2

std_msgs/Header header
string scan_id
bool pass
Metric[] metrics
string summary
uint8 verdict
geometry_msgs/Point[] defect_centres
float64[] defect_peaks_mm
float64[] defect_areas_mm2
float64[] reference_from_scan
string report_path
