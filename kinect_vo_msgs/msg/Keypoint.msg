# One detected keypoint, as OpenCV's cv::KeyPoint describes it (pixel position as detected, i.e. distorted).
float32 x          # column [px]
float32 y          # row [px]
float32 size       # diameter of the meaningful neighbourhood [px]
float32 angle      # orientation [deg], -1 when not computed
float32 response   # detector response [-] (strongest features are kept)
int32 octave       # pyramid level the keypoint was detected on [-]
