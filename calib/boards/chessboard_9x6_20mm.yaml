# A 9×6-square chessboard of 20 mm squares (8×5 inner corners) with a 10 mm white
# margin: 200 × 140 mm printed, about 1/2 of the stereo field of view at 0.7 m.
squares_x: 9
squares_y: 6
square_size_mm: 20.0
margin_mm: 10.0
