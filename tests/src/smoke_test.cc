#include <gtest/gtest.h>

#include "src/config.h"

TEST(Smoke, LoadsPaperConfig) {
  const auto cfg = adaptune::LoadConfig(std::string(ADAPTUNE_CONFIG_DIR) + "/paper.json");
  EXPECT_DOUBLE_EQ(cfg.plant.coef.Me, -77.38);
}
