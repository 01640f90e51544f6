std_msgs/Header header
string scan_id
bool pass
Metric[] metrics
string summary
