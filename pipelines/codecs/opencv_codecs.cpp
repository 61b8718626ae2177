// OpenCV's image codecs as a module that `mimic` loads only when a command reads or writes an
// image (pipelines/cli/image_codec.hpp): Debian's libopencv_imgcodecs pulls in about 140 shared
// libraries (GDAL, GDCM, HDF5, libheif, ...) whose loading and start-up took about 0.1 s of CPU
// and 0.2-0.5 s of wall time on every start of every subcommand, most of which never touch an
// image. The two functions are plain C symbols so that the command can find them with dlsym().
#include <cstddef>
#include <exception>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

extern "C" {

// cv::imdecode(bytes, flags) into *out (empty when OpenCV cannot decode them). False, with
// *error set, when OpenCV threw.
__attribute__((visibility("default"))) bool mimic_codecs_decode(const unsigned char* data,
                                                                std::size_t size, int flags,
                                                                cv::Mat* out,
                                                                std::string* error) noexcept {
  try {
    *out = cv::imdecode(cv::Mat(1, int(size), CV_8UC1, const_cast<unsigned char*>(data)), flags);
    return true;
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
}

// cv::imencode(ext, image, params) into *out. False, with *error set, when OpenCV cannot.
__attribute__((visibility("default"))) bool mimic_codecs_encode(const char* ext,
                                                                const cv::Mat* image,
                                                                const std::vector<int>* params,
                                                                std::vector<unsigned char>* out,
                                                                std::string* error) noexcept {
  try {
    if (cv::imencode(ext, *image, *out, *params)) return true;
    *error = std::string("OpenCV cannot encode ") + ext;
  } catch (const std::exception& e) {
    *error = e.what();
  }
  return false;
}
}
