#include "model_test_util.hpp"

#include "core/humanoid.hpp"
#include "core/ipca.hpp"

namespace mimic_run_test {

void make_model(const std::filesystem::path& path, int frames) {
  mimic::Config cfg;
  cfg.k = 2;
  mimic::IncrementalPca m(cfg);
  m.set_layout(mimic::humanoid::layout());
  for (int i = 0; i < 4; ++i) {
    mimic::Sequence s;
    s.X = Eigen::MatrixXd::Random(Eigen::Index(mimic::humanoid::layout().rows()), frames) * 10.0;
    s.label = i % 2 ? "M1" : "M2";
    m.update(s);
  }
  m.save(path.string());
}

}  // namespace mimic_run_test
