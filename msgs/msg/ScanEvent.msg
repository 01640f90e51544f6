uint8 START=0
uint8 COMPLETE=1
uint8 ABORT=2

std_msgs/Header header
string scan_id
uint8 event
uint32 frame_count
uint32 line_positions
string message
