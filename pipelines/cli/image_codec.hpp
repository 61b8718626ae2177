// Reading and writing images (marker suggestions from a photo, the studio's JPEG frames) through
// OpenCV's codecs, loaded on first use from a module beside the command
// (pipelines/codecs/opencv_codecs.cpp says why: linking them made every start of `mimic` load
// about 140 shared libraries).
#pragma once

#include <opencv2/core.hpp>
#include <string_view>
#include <vector>

namespace mimic::cli {

// cv::imdecode(bytes, cv::IMREAD_COLOR): 8-bit BGR, empty when the bytes are not an image OpenCV
// decodes. Throws mimic::Error when the codecs cannot be loaded.
cv::Mat decode_image(std::string_view bytes);

// cv::imencode(".jpg", bgr, {cv::IMWRITE_JPEG_QUALITY, quality}). Throws mimic::Error when the
// codecs cannot be loaded or OpenCV cannot encode the image.
std::vector<unsigned char> encode_jpeg(const cv::Mat& bgr, int quality);

}  // namespace mimic::cli
