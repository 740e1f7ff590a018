#include "pivot/interp/parameters.hpp"

namespace pivot::interp {

double DefaultParameters::value(int number) const {
  switch (number) {
    case 12321:
      return 0;  // G68.3 vertical axis: the reference tool axis
    case 19697:
      return 3;  // reference tool axis: +Z
    case 12322:
      return 1;  // deg
    case 3410:
      return 0.02;
    default:
      return 0;
  }
}

}  // namespace pivot::interp
