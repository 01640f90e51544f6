# A ChArUco-like board: a chessboard with a unique 4×4-bit marker in every white
# square (calib/src/board.rs, calib/src/dictionary.rs), so that a view of part of
# the board still names its corners.
kind: charuco
squares_x: 9
squares_y: 6
square_size_mm: 30.0
marker_size_mm: 18.0  # side incl. the one-cell black border; 1/2–3/4 of a square
margin_mm: 10.0
