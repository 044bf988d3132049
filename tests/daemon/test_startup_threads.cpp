// Start-up on several threads (contactd::threadedForEach): every task runs
// once, on more than one thread, errors come back as a loop in order gives
// them, and the surfaces built that way answer as those built in order.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "contact/mesh_surface.hpp"
#include "contact/robot_model.hpp"
#include "contactd/startup_threads.hpp"

namespace {

using contactd::threadedForEach;

TEST(StartupThreads, EveryTaskRunsExactlyOnce) {
  for (const int threads : {1, 2, 4, 16}) {
    for (const int count : {0, 1, 2, 7, 1000}) {
      std::vector<std::atomic<int>> runs(count);
      threadedForEach(threads)(count, [&](int k) { runs[k].fetch_add(1); });
      for (int k = 0; k < count; ++k)
        ASSERT_EQ(runs[k].load(), 1) << threads << " threads, task " << k << " of " << count;
    }
  }
}

TEST(StartupThreads, TwoThreadsRunTasksAtTheSameTime) {
  // Task 0 waits (up to 10 s) until another task has started on another
  // thread: with one thread it would wait alone and time out.
  std::mutex mu;
  std::condition_variable cv;
  std::set<std::thread::id> ids;
  bool together = false;
  threadedForEach(2)(4, [&](int k) {
    std::unique_lock<std::mutex> lock(mu);
    ids.insert(std::this_thread::get_id());
    if (k == 0) {
      together = cv.wait_for(lock, std::chrono::seconds(10), [&] { return ids.size() >= 2; });
    } else {
      cv.notify_all();
    }
  });
  EXPECT_TRUE(together);
  EXPECT_EQ(ids.size(), 2u);
}

TEST(StartupThreads, TheLeastFailingTaskIsRethrownAfterAllHaveRun) {
  for (const int threads : {2, 3, 8}) {
    std::vector<std::atomic<int>> runs(10);
    std::string what;
    try {
      threadedForEach(threads)(10, [&](int k) {
        runs[k].fetch_add(1);
        if (k == 7 || k == 3) throw std::runtime_error("task " + std::to_string(k));
      });
    } catch (const std::runtime_error& e) {
      what = e.what();
    }
    EXPECT_EQ(what, "task 3") << threads << " threads";
    for (int k = 0; k < 10; ++k) EXPECT_EQ(runs[k].load(), 1) << threads << " threads, task " << k;
  }
  // One thread: in order, the first error ends it.
  std::vector<int> ran;
  EXPECT_THROW(threadedForEach(1)(10,
                                  [&](int k) {
                                    ran.push_back(k);
                                    if (k == 3) throw std::runtime_error("task 3");
                                  }),
               std::runtime_error);
  EXPECT_EQ(ran, (std::vector<int>{0, 1, 2, 3}));
}

TEST(StartupThreads, AvailableCpusIsWithinTheMachine) {
  const int cpus = contactd::availableCpus();
  EXPECT_GE(cpus, 1);
  const unsigned hw = std::thread::hardware_concurrency();
  if (hw > 0) EXPECT_LE(cpus, static_cast<int>(hw));
}

TEST(StartupThreads, SurfacesBuiltOnThreadsAnswerAsThoseBuiltInOrder) {
  const contact::RobotModel model =
      contact::loadUrdf(std::string(CONTACT_SOURCE_DIR) + "/config/lwr4plus/lwr4plus.urdf");
  const contact::LinkSurfaces in_order(model);
  contact::SurfaceOptions options;
  options.for_each = threadedForEach(4);
  const contact::LinkSurfaces threaded(model, options);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> step(0.0, 0.002);
  int queries = 0;
  for (int b = 0; b < model.n(); ++b) {
    ASSERT_EQ(threaded.numTriangles(b), in_order.numTriangles(b));
    for (int t = 0; t < in_order.numTriangles(b); ++t)
      ASSERT_EQ(threaded.touchable(b, t), in_order.touchable(b, t)) << "link " << b << " triangle " << t;
    EXPECT_EQ(threaded.touchableArea(b), in_order.touchableArea(b));
    // A random walk over the surface, as the filter's particles take it:
    // each step's answer is the next step's hint (the near lists).
    std::uniform_real_distribution<double> U(0.0, 1.0);
    contact::SurfacePoint at = in_order.samplePoint(b, U(rng), U(rng), U(rng));
    ASSERT_GE(at.triangle, 0);
    for (int i = 0; i < 300; ++i) {
      const contact::Vec3 p = at.point + contact::Vec3(step(rng), step(rng), step(rng));
      contact::SurfacePoint x, y;
      ASSERT_TRUE(in_order.closestTouchablePoint(b, p, at.triangle, &x));
      ASSERT_TRUE(threaded.closestTouchablePoint(b, p, at.triangle, &y));
      ASSERT_EQ(x.triangle, y.triangle) << "link " << b << " step " << i;
      ASSERT_EQ(x.point, y.point);
      at = x;
      ++queries;
    }
  }
  EXPECT_EQ(queries, 7 * 300);
}

}  // namespace
