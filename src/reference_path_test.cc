// Payload paths from data and from code (reference_path.h): the waypoint spline's
// interpolation, exact derivatives and continuity, and both sources flown through the
// ReferenceGenerator (the same sample as the equivalent expressions, no allocation).
#include "cotrans/reference_path.h"

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cotrans/reference.h"
#include "testing/alloc_guard.h"  // defines the counting allocator: this file only
#include "testing/section_v.h"

namespace cotrans {
namespace {

using ::testing::HasSubstr;

WaypointPath make_path(const std::vector<double>& t, const std::vector<Vec3>& p) {
  std::string err;
  auto w = WaypointPath::create(t, p, &err);
  EXPECT_TRUE(w) << err;
  return w ? *w : *WaypointPath::create({0.0, 1.0}, {Vec3::Zero(), Vec3::Zero()}, nullptr);
}

PathJet jet(const PathSource& s, double t, int order = 4) {
  PathJet d = PathJet::Zero();
  EXPECT_TRUE(s.derivatives(t, order, d)) << "t = " << t;
  return d;
}

// An irregular 3-D path: uneven times, turns in every axis.
WaypointPath wiggly() {
  return make_path({0.0, 0.7, 2.0, 2.4, 4.0, 6.5},
                   {Vec3(0, 0, -1), Vec3(0.5, 0.2, -1.3), Vec3(1.2, -0.4, -1.1),
                    Vec3(1.3, -0.3, -1.6), Vec3(2.5, 0.8, -2.0), Vec3(3.0, 0.0, -1.5)});
}

TEST(WaypointPath, PassesThroughEveryWaypoint) {
  // GIVEN an irregular waypoint list
  const WaypointPath w = wiggly();
  const std::vector<Vec3> p = {Vec3(0, 0, -1), Vec3(0.5, 0.2, -1.3), Vec3(1.2, -0.4, -1.1),
                               Vec3(1.3, -0.3, -1.6), Vec3(2.5, 0.8, -2.0), Vec3(3.0, 0.0, -1.5)};
  // WHEN evaluated at the waypoint times, THEN it is at the waypoints
  for (size_t j = 0; j < p.size(); ++j) {
    EXPECT_LT((Vec3(jet(w, w.times()[j]).col(0)) - p[j]).norm(), 1e-12) << "waypoint " << j;
  }
}

TEST(WaypointPath, DerivativesAreExactInsideAndContinuousToAccelerationAtTheKnots) {
  // GIVEN the irregular path
  const WaypointPath w = wiggly();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 7.5);  // inside and both tangent lines
  const double h = 1e-4;
  for (int trial = 0; trial < 200; ++trial) {
    const double t = u(rng);
    bool near_knot = false;
    for (double tk : w.times()) near_knot = near_knot || std::fabs(t - tk) < 3 * h;
    if (near_knot) continue;
    // WHEN differenced away from the knots
    const PathJet j0 = jet(w, t), p1 = jet(w, t + h), m1 = jet(w, t - h), p2 = jet(w, t + 2 * h),
                  m2 = jet(w, t - 2 * h);
    // THEN every derivative is the central difference of the one below (cubic pieces: the
    //      4th-order difference is exact up to rounding), and the 4th is zero
    for (int k = 0; k < 4; ++k) {
      const Vec3 fd = (-p2.col(k) + 8 * p1.col(k) - 8 * m1.col(k) + m2.col(k)) / (12 * h);
      EXPECT_LT((Vec3(j0.col(k + 1)) - fd).norm(), 1e-8) << "t = " << t << ", k = " << k;
    }
    EXPECT_EQ(Vec3(j0.col(4)), Vec3::Zero());
  }
  // AND at every knot the value, velocity and acceleration do not jump (C2)
  for (double tk : w.times()) {
    const PathJet a = jet(w, tk - 1e-10), b = jet(w, tk + 1e-10);
    for (int k = 0; k <= 2; ++k) {
      EXPECT_LT((a.col(k) - b.col(k)).norm(), 1e-7) << "knot " << tk << ", k = " << k;
    }
  }
  // AND the natural ends have no curvature
  EXPECT_LT(jet(w, 0.0).col(2).norm(), 1e-12);
  EXPECT_LT(jet(w, 6.5).col(2).norm(), 1e-12);
}

TEST(WaypointPath, ConstantVelocityGivesZeroAcceleration) {
  // GIVEN waypoints on a straight line flown at 0.5 m/s, uneven times
  const Vec3 v(0.5, -0.25, 0.125), p0(1.0, 2.0, -3.0);
  const std::vector<double> t = {0.0, 1.0, 1.5, 3.0, 7.0};
  std::vector<Vec3> p;
  for (double tj : t) p.push_back(p0 + tj * v);
  const WaypointPath w = make_path(t, p);
  // WHEN evaluated anywhere, also beyond both ends
  for (double s : {-2.0, 0.0, 0.3, 1.2, 2.9, 6.99, 7.0, 9.0}) {
    const PathJet d = jet(w, s);
    // THEN it is the line: the velocity is v, acceleration and jerk are zero
    EXPECT_LT((Vec3(d.col(0)) - (p0 + s * v)).norm(), 1e-13) << s;
    EXPECT_LT((Vec3(d.col(1)) - v).norm(), 1e-13) << s;
    EXPECT_LT(d.col(2).norm(), 1e-13) << s;
    EXPECT_LT(d.col(3).norm(), 1e-13) << s;
  }
}

TEST(WaypointPath, CreateRejectsBadDataNamingTheEntry) {
  std::string err;
  EXPECT_FALSE(WaypointPath::create({0.0}, {Vec3::Zero()}, &err));
  EXPECT_THAT(err, HasSubstr("at least 2"));
  EXPECT_FALSE(WaypointPath::create({0.0, 1.0}, {Vec3::Zero()}, &err));
  EXPECT_THAT(err, HasSubstr("1 positions for 2 times"));
  EXPECT_FALSE(WaypointPath::create({0.0, 1.0, 1.0}, {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()}, &err));
  EXPECT_THAT(err, HasSubstr("waypoints.t[2]"));
  EXPECT_FALSE(WaypointPath::create({0.0, 1.0}, {Vec3::Zero(), Vec3(NAN, 0, 0)}, &err));
  EXPECT_THAT(err, HasSubstr("waypoints.p[1]"));
}

// ---------------------------------------------------------------------------------------
// Through the generator
// ---------------------------------------------------------------------------------------

using testing::section_v_geometry;

ReferenceGenerator make(const ReferenceSpec& spec) {
  std::string error;
  auto g = ReferenceGenerator::create(spec, section_v_geometry(), ConstraintSpec{}, &error);
  EXPECT_TRUE(g.has_value()) << error;
  return std::move(*g);
}

// Section V's path (with its 10 rad/s term slowed for the balanced rule) as a planner: a
// callable that differentiates the same expressions.
std::shared_ptr<const PathSource> callable_of(const std::array<std::string, 3>& text) {
  std::vector<Expression> e;
  for (const std::string& s : text) e.push_back(*Expression::parse(s, nullptr));
  return std::make_shared<FunctionPath>([e](double t, int order, PathJet& d) {
    double row[kPathOrder + 1];
    for (int a = 0; a < 3; ++a) {
      if (!e[static_cast<size_t>(a)].eval(t, order, row).ok()) return false;
      for (int k = 0; k <= order; ++k) d(a, k) = row[k];
    }
    return true;
  });
}

template <class M>
double relative_error(const M& a, const M& b) {
  double worst = 0.0;
  for (Eigen::Index k = 0; k < b.cols(); ++k) {
    const double scale = std::max(1e-300, b.col(k).cwiseAbs().maxCoeff());
    worst = std::max(worst, (a.col(k) - b.col(k)).cwiseAbs().maxCoeff() / scale);
  }
  return worst;
}

double sample_error(const ReferenceSample& a, const ReferenceSample& b) {
  double e = std::max({relative_error(a.p_dL, b.p_dL), relative_error(a.p_dL_formation, b.p_dL_formation),
                       relative_error(a.Theta_dL, b.Theta_dL)});
  for (size_t i = 0; i < b.p_di.size(); ++i) {
    e = std::max({e, relative_error(a.p_di[i], b.p_di[i]), relative_error(a.e_di[i], b.e_di[i]),
                  b.T_ref[i].isZero() ? (a.T_ref[i].isZero() ? 0.0 : 1.0)
                                      : relative_error(a.T_ref[i], b.T_ref[i])});
  }
  return e;
}

struct FlownCase {
  const char* name;
  FormationRule rule;
  double filter_bandwidth;
};

TEST(PathSource, CallableGivesTheSameSampleAsTheExpressions) {
  const std::array<std::string, 3> path = {"0.2*t - 0.35", "3.5*sin(0.15*t)",
                                           "-0.2*t + 0.01*sin(10*t) - 1.5"};
  for (const FlownCase c : {FlownCase{"lookahead", FormationRule::kLookahead, 0.0},
                            FlownCase{"balanced", FormationRule::kBalanced, 0.0},
                            FlownCase{"balanced + filter", FormationRule::kBalanced, 2.0}}) {
    // GIVEN Section V's path as expressions and as a callable planner, for each rule
    ReferenceSpec spec;
    spec.payload_position = path;
    spec.payload_euler = {"0.1*sin(0.3*t)", "0", "0.05*t"};
    spec.formation.rule = c.rule;
    spec.formation.filter_bandwidth = c.filter_bandwidth;
    const ReferenceGenerator ge = make(spec);
    spec.payload_position = {"nonsense(", "", ""};  // not read: the source replaces them
    spec.payload_path = callable_of(path);
    const ReferenceGenerator gc = make(spec);
    for (double t : {0.0, 3.3, 17.2, 39.0}) {
      // WHEN both are sampled (with the filter: from their own warm starts)
      std::vector<double> xe, xc;
      if (ge.filter()) {
        ASSERT_NE(gc.filter(), nullptr);
        xe.resize(static_cast<size_t>(ge.filter()->state_size()));
        xc.resize(xe.size());
        ASSERT_EQ(ge.filter()->initial_state(t, xe.data()), ReferenceFilter::Start::kSteadyState);
        ASSERT_EQ(gc.filter()->initial_state(t, xc.data()), ReferenceFilter::Start::kSteadyState);
        for (size_t i = 0; i < xe.size(); ++i)
          EXPECT_NEAR(xc[i], xe[i], 1e-12 * (1.0 + std::fabs(xe[i]))) << c.name << " state " << i;
      }
      ReferenceSample se = ge.make_sample(), sc = gc.make_sample();
      ReferenceFault f;
      ASSERT_TRUE(ge.sample(t, se, &f, xe.empty() ? nullptr : xe.data())) << ge.describe(f);
      ASSERT_TRUE(gc.sample(t, sc, &f, xe.empty() ? nullptr : xe.data())) << gc.describe(f);
      // THEN every signal and derivative is the same to rounding (the callable's
      //      derivatives pass through k! once more)
      EXPECT_LT(sample_error(sc, se), 1e-12) << c.name << " at t = " << t;
    }
  }
}

TEST(PathSource, WaypointsFlownThroughTheGeneratorAreThePath) {
  // GIVEN the waypoint spline as the balanced formation's path, filtered (m = 4)
  ReferenceSpec spec;
  spec.payload_path = std::make_shared<WaypointPath>(
      make_path({0.0, 5.0, 10.0, 15.0, 20.0},
                {Vec3(0, 0, -2), Vec3(0.5, 0.2, -2.1), Vec3(1.2, -0.2, -2.0),
                 Vec3(1.6, 0.1, -2.3), Vec3(2.0, 0.0, -2.2)}));
  spec.formation.filter_bandwidth = 2.0;
  const ReferenceGenerator g = make(spec);
  ASSERT_NE(g.filter(), nullptr);
  std::vector<double> x(static_cast<size_t>(g.filter()->state_size()));
  ASSERT_EQ(g.filter()->initial_state(7.3, x.data()), ReferenceFilter::Start::kSteadyState);
  // WHEN sampled
  ReferenceSample s = g.make_sample();
  ReferenceFault f;
  ASSERT_TRUE(g.sample(7.3, s, &f, x.data())) << g.describe(f);
  // THEN p_dL and its derivatives are the spline's
  const PathJet d = jet(*spec.payload_path, 7.3, kRefOrder);
  EXPECT_LT((s.p_dL - d.leftCols<kRefOrder + 1>()).cwiseAbs().maxCoeff(), 1e-14);
  // AND the formation hangs below the team, carrying the payload
  double total = 0.0;
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_GT(s.e_di[i](2, 0), 0.0);
    total += s.T_ref[i](0, 0) * s.e_di[i](2, 0);
  }
  EXPECT_NEAR(total, 2.0 * (9.81 - s.p_dL_formation(2, 2)), 1e-9);
}

TEST(PathSource, AFailingSourceIsAFaultNamingTheKey) {
  // GIVEN a planner that has no path before t = 1
  ReferenceSpec spec;
  spec.formation.rule = FormationRule::kLookahead;
  spec.payload_path = std::make_shared<FunctionPath>([](double t, int order, PathJet& d) {
    d.leftCols(order + 1).setZero();
    return t >= 1.0;
  });
  const ReferenceGenerator g = make(spec);
  ReferenceSample s = g.make_sample();
  ReferenceFault f;
  // WHEN sampled at t = 0.5, THEN the fault names reference.payload_path and the time
  EXPECT_FALSE(g.sample(0.5, s, &f));
  EXPECT_EQ(f.signal, ReferenceFault::Signal::kPayloadPath);
  EXPECT_THAT(g.describe(f), HasSubstr("reference.payload_path"));
  EXPECT_THAT(g.describe(f), HasSubstr("t = 0.5"));
  EXPECT_TRUE(g.sample(1.5, s, &f)) << g.describe(f);
}

TEST(PathSource, SamplingDoesNotAllocate) {
  // GIVEN a generator on waypoints and one on a callable (balanced, filtered)
  ReferenceSpec spec;
  spec.formation.filter_bandwidth = 2.0;
  spec.payload_path = std::make_shared<WaypointPath>(wiggly());
  const ReferenceGenerator gw = make(spec);
  spec.payload_path = callable_of({"0.2*t", "sin(0.1*t)", "-2"});
  const ReferenceGenerator gc = make(spec);
  ASSERT_TRUE(testing::allocation_counter_works());
  for (const ReferenceGenerator* g : {&gw, &gc}) {
    ReferenceSample s = g->make_sample();
    std::vector<double> x(static_cast<size_t>(g->filter()->state_size()));
    ASSERT_NE(g->filter()->initial_state(0.0, x.data()), ReferenceFilter::Start::kFailed);
    bool ok = true;
    // WHEN sampled 2000 times and the filter's derivative taken
    std::vector<double> xdot(x.size());
    const long n = testing::count_allocations([&] {
      for (int k = 0; k < 2000; ++k) {
        ok = g->sample(0.003 * k, s, nullptr, x.data()) && ok;
        ok = g->filter()->derivative(0.003 * k, x.data(), xdot.data()) && ok;
      }
    });
    // THEN nothing was allocated
    EXPECT_TRUE(ok);
    EXPECT_EQ(n, 0);
  }
}

}  // namespace
}  // namespace cotrans
