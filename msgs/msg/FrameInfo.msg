uint8 LINE=0
uint8 BLACK=1
uint8 WHITE=2
uint8 TEXTURE=3

std_msgs/Header header
string scan_id
uint8 kind
uint32 frame_index
float64 projector_column
