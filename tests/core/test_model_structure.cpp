// The model-structure unit on its own: the concurrency points of the LWR's axes.
#include "contact/model_structure.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

namespace contact {
namespace {

TEST(ModelStructure, FindsTheShoulderConcurrencyPoints) {
  const RobotModel model = loadUrdf(testing::kLwrUrdf);
  const ModelStructure s(model);
  Vec3 O;
  EXPECT_FALSE(s.concurrencyPoint(0, &O));  // one axis: a line, not a point
  ASSERT_TRUE(s.concurrencyPoint(1, &O));   // joints 1, 2 meet at the shoulder
  EXPECT_LT(O.norm(), 1e-9);
  ASSERT_TRUE(s.concurrencyPoint(2, &O));  // joints 1..3 too; 0.2 m below link 3's origin
  EXPECT_LT((O - Vec3(0, 0, -0.2)).norm(), 1e-9);
  for (int link = 3; link < model.n(); ++link) EXPECT_FALSE(s.concurrencyPoint(link, &O)) << link;
  EXPECT_FALSE(s.concurrencyPoint(-1, &O));
  EXPECT_FALSE(s.concurrencyPoint(model.n(), &O));
}

}  // namespace
}  // namespace contact
