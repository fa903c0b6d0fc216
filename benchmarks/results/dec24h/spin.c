// A dependent-chain-free FP loop: per-thread throughput alone vs with a second copy running.
#include <stdio.h>
#include <time.h>
static double now(void){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec+t.tv_nsec*1e-9;}
int main(void){
  double a[8]={1,1.1,1.2,1.3,1.4,1.5,1.6,1.7}, m=1.0000001, s=1e-9;
  long n=400000000; double t0=now();
  for(long i=0;i<n;i++){ for(int k=0;k<8;k++) a[k]=a[k]*m+s; }
  double t=now()-t0; double x=0; for(int k=0;k<8;k++) x+=a[k];
  printf("%.3f ns/iter (%g)\n", t/n*1e9, x);
  return 0;
}
