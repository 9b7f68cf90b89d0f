// lacam3_test: checks of the collision table that SUO and the refiners rely on.
// Prints one line per failed check and exits 1 if any failed.
#include "checker.hpp"
#include "collision_table.hpp"

namespace {

using mapf::Checker;

void check_collision_table(Checker& c) {
  lacam3::CollisionTable table(9);
  c.expect(table.collisions() == 0 && table.horizon() == 0, "empty table");
  table.enroll(0, {0, 1, 2});
  c.expect(table.step_cost(3, 1, 0) == 1, "vertex collision with an enrolled path");
  c.expect(table.step_cost(1, 0, 0) == 1, "swap collision");
  c.expect(table.step_cost(5, 4, 0) == 0, "free step");
  c.expect(table.step_cost(5, 2, 6) == 1, "stepping on a parked agent");
  c.expect(table.is_parking(2) && !table.is_parking(1), "parking cells");
  c.expect(table.last_visit(1) == 1 && table.last_visit(8) == -1, "last visits");
  table.enroll(1, {4, 1, 5});
  c.expect(table.collisions() == 1, "enrolled paths collide once");
  table.remove(1, {4, 1, 5});
  c.expect(table.collisions() == 0, "removing a path takes its collisions away");
  c.expect(table.step_cost(3, 1, 0) == 1, "the remaining path is still counted");
}

}  // namespace

int main() {
  Checker checker;
  check_collision_table(checker);
  return checker.finish();
}
