# The 21 MediaPipe hand keypoints of one hand, in image pixels (u in x, v in y).
Header header
int16[] x
int16[] y
