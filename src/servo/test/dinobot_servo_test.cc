#include "odil/servo/dinobot_servo.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"

namespace odil::servo {
namespace {

using geometry::Pose;

TEST(MutualNearestNeighbours, RecoversAPermutationAndDropsUnpairedRows) {
  const std::uint64_t seed = 7;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0.0f, 1.0f);
  cv::Mat a(60, 128, CV_32F);
  for (int i = 0; i < a.rows; ++i) {
    for (int j = 0; j < a.cols; ++j) a.at<float>(i, j) = n(rng);
  }
  // b: a's rows permuted with a little noise, plus 40 unrelated rows.
  std::vector<int> permutation(a.rows);
  for (int i = 0; i < a.rows; ++i) permutation[i] = i;
  std::shuffle(permutation.begin(), permutation.end(), rng);
  cv::Mat b(a.rows + 40, a.cols, CV_32F);
  for (int i = 0; i < a.rows; ++i) {
    for (int j = 0; j < a.cols; ++j) {
      b.at<float>(permutation[i], j) = a.at<float>(i, j) + 0.05f * n(rng);
    }
  }
  for (int i = a.rows; i < b.rows; ++i) {
    for (int j = 0; j < b.cols; ++j) b.at<float>(i, j) = 3.0f * n(rng);
  }
  const std::vector<DescriptorPair> pairs = MutualNearestNeighbours(a, b);
  ASSERT_EQ(pairs.size(), static_cast<std::size_t>(a.rows)) << "seed " << seed;
  for (const DescriptorPair& p : pairs) {
    EXPECT_EQ(p.index_b, permutation[p.index_a]) << "seed " << seed;
    EXPECT_NEAR(p.distance, cv::norm(a.row(p.index_a), b.row(p.index_b), cv::NORM_L2), 1e-3);
  }
}

TEST(AlignBestPairs, RecoversAKnownTransformFromTheBestPairs) {
  const std::uint64_t seed = 9;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Pose X_CwCwB(geometry::ExpSO3(Eigen::Vector3d(0.1, -0.2, 0.35)),
                     Eigen::Vector3d(0.03, -0.02, 0.08));
  std::vector<LiftedPair> pairs;
  // 30 exact correspondences with small descriptor distances, and 10 wrong ones with larger
  // distances: only the num_best (30) best enter the SVD, so the wrong ones must not matter.
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector3d p_CwB(0.1 * u(rng), 0.1 * u(rng), 0.3 + 0.05 * u(rng));
    pairs.push_back({p_CwB, X_CwCwB * p_CwB, static_cast<float>(0.1 + 0.1 * (u(rng) + 1.0))});
  }
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d p(0.1 * u(rng), 0.1 * u(rng), 0.3);
    pairs.push_back({p, Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.4),
                     static_cast<float>(0.5 + 0.1 * (u(rng) + 1.0))});
  }
  std::shuffle(pairs.begin(), pairs.end(), rng);
  std::vector<LiftedPair> copy = pairs;
  const std::optional<Pose> estimate = AlignBestPairs(&copy, 30);
  ASSERT_TRUE(estimate.has_value());
  // Exact data: Kabsch residual ~1e-15; 1e-9 leaves ample room for rounding.
  EXPECT_LT(geometry::TranslationDistance(*estimate, X_CwCwB), 1e-9) << "seed " << seed;
  EXPECT_LT(geometry::RotationDistance(*estimate, X_CwCwB), 1e-9) << "seed " << seed;
  // No outlier model: with all 40 pairs, the wrong ones bias the SVD (what DINOBot accepts).
  copy = pairs;
  const std::optional<Pose> with_outliers = AlignBestPairs(&copy, 40);
  ASSERT_TRUE(with_outliers.has_value());
  EXPECT_GT(geometry::TranslationDistance(*with_outliers, X_CwCwB), 1e-3);
  // Fewer than 3 pairs: no estimate.
  copy.resize(2);
  EXPECT_FALSE(AlignBestPairs(&copy, 30).has_value());
}

TEST(ComputeDenseSift, OneUprightDescriptorPerGridCellInsideTheMask) {
  cv::Mat gray(96, 128, CV_8UC1);
  cv::randu(gray, 0, 255);
  cv::Mat mask = cv::Mat::zeros(gray.size(), CV_8UC1);
  mask(cv::Rect(32, 16, 64, 48)).setTo(255);
  const DenseDescriptors all = ComputeDenseSift(gray, cv::Mat(), 8, 4.0);
  EXPECT_EQ(all.pixels.size(), static_cast<std::size_t>((128 / 8) * (96 / 8)));
  EXPECT_EQ(all.descriptors.rows, static_cast<int>(all.pixels.size()));
  EXPECT_EQ(all.descriptors.cols, 128);
  const DenseDescriptors masked = ComputeDenseSift(gray, mask, 8, 4.0);
  EXPECT_EQ(masked.pixels.size(), static_cast<std::size_t>(8 * 6));
  for (const cv::Point2f& p : masked.pixels) {
    EXPECT_NE(mask.at<std::uint8_t>(cvRound(p.y), cvRound(p.x)), 0);
  }
  // The same cell described in both sets gives the same descriptor (dense, deterministic).
  const std::vector<DescriptorPair> pairs = MutualNearestNeighbours(masked.descriptors,
                                                                    all.descriptors);
  int identical = 0;
  for (const DescriptorPair& p : pairs) {
    if (masked.pixels[p.index_a] == all.pixels[p.index_b] && p.distance < 1e-3f) ++identical;
  }
  EXPECT_EQ(identical, masked.descriptors.rows);
}

TEST(DinoBotServoOptions, ValidateNamesTheField) {
  EXPECT_NO_THROW(DinoBotServoOptions{}.Validate());
  const auto message = [](const DinoBotServoOptions& o) {
    try {
      o.Validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  DinoBotServoOptions o;
  o.num_correspondences = o.min_correspondences - 1;
  EXPECT_NE(message(o).find("DinoBotServoOptions.num_correspondences"), std::string::npos);
  o = {};
  o.step_fraction = 1.5;
  EXPECT_NE(message(o).find("step_fraction"), std::string::npos);
  o = {};
  o.image_scale = 0.0;
  EXPECT_NE(message(o).find("image_scale"), std::string::npos);
  o = {};
  o.min_correspondences = 2;
  EXPECT_NE(message(o).find("min_correspondences"), std::string::npos);
}

}  // namespace
}  // namespace odil::servo
