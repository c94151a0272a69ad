// Links CHOLMOD through deform::cholmod.
#include <cholmod.h>

int main() {
  cholmod_common c;
  cholmod_start(&c);
  const int ok = c.status == CHOLMOD_OK;
  cholmod_finish(&c);
  return ok ? 0 : 1;
}
