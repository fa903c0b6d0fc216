#include <stdio.h>
#include <time.h>
#include <immintrin.h>
static double now(void){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec+t.tv_nsec*1e-9;}
int main(void){
  __m256d a[12]; for(int k=0;k<12;k++) a[k]=_mm256_set1_pd(1.0+k*0.01);
  __m256d m=_mm256_set1_pd(1.0000001), s=_mm256_set1_pd(1e-9);
  long n=200000000; double t0=now();
  for(long i=0;i<n;i++){ for(int k=0;k<12;k++) a[k]=_mm256_add_pd(_mm256_mul_pd(a[k],m),s); }
  double t=now()-t0; double x=0; for(int k=0;k<12;k++){ double b[4]; _mm256_storeu_pd(b,a[k]); x+=b[0]+b[3]; }
  printf("%.3f ns/iter, %.2f vector ops per ns (%g)\n", t/n*1e9, 24.0*n/(t*1e9), x);
  return 0;
}
