/* McLaughlin (1994), Appendix A, "A program for the synthetic generation of walkers",
 * transcribed from the thesis text (shared/seed/000_ee87f12b8c2b565f.txt) for
 * tests/model/test_cutting.py, which compiles it with the system C compiler.
 *
 * Changes from the printed text, all marked "TEST:" or "TYPO:" below:
 *  - TEST: the IRIS GL headers (<gl/gl.h>, <device.h>) do not exist off an SGI, so the GL
 *    calls are stubs; pnt2() prints "P x y" (what would be drawn) and a line
 *    "F j i" + the 13 joint positions (x, y + YTRANS) is printed before the draw portion.
 *  - TYPO (as gaitfit/model/cutting.py item 9, plus full prototypes): ':' for ';', '\le' '\ge' '\mid' for
 *    '<=' '>=' '||', "hip-sy" rejoined, "*leg" for the second "*lleg" parameter, the
 *    braces the typesetting dropped (function bodies, loop bodies, the i == 180 block),
 *    tiltNhip declared, SIA sized 541 (ankl_tbl writes SIA[540]).
 * Nothing else is changed: float variables, integer TORSO and DELAY, RAD 0.017453, the
 * calc_lean call with float pointers for its int *xpos, *ypos parameters.
 */
/* BEGIN PROGRAM*/
/*CALL NEEDED LIBRARIES*/
#include <stdio.h>
#include <math.h>
/* TEST: IRIS GL stubs */
static void prefsize(int w, int h) { (void)w; (void)h; }
static void foreground(void) {}
static void winopen(const char *s) { (void)s; }
static void doublebuffer(void) {}
static void RGBmode(void) {}
static void gconfig(void) {}
static void RGBcolor(int r, int g, int b) { (void)r; (void)g; (void)b; }
static void clear(void) {}
static void swapbuffers(void) { printf("S\n"); }
static void pnt2(float x, float y) { printf("P %.9g %.9g\n", x, y); }
/*DEFINE SYMBOLIC CONSTANTS*/
#define RAD 0.017453
                             /* degrees to radians conversion */
#define TORSO 85
                             /* sets the torso length */
#define YTRANS 200
                             /* places the points within the draw window */
/*INITIALIZE FUNTIONS*/
/* TYPO: the printed declarations are empty ("float swings();"); with them an ANSI C
 * compiler passes the float arguments as doubles to float parameters, so the full
 * prototypes of the definitions below are given. */
float hipsNshldrs(float *hipsx, float *hipsy, float *shldrs, float *shldrsx,
                  float *shldrsy, float *stride);
float armsNlegs(float *uleg, float *lleg, float *leg, float *uarm, float *larm);
float hstepNbounce(float *hstep, float *boing, float stride, float hipsx, float hipsy,
                   float leg);
float swings(float *swfem, float *swhum, float *swuln, float *swtib, float hstep,
             float leg, float stride, float shldrsx, float hipsx);
float tiltNhip(float *femtilt, float *hipcorr, float stride, float leg, float swfem);
float sin_tbl(float sinval[]);
float ankl_tbl(float sinank[]);
float ankl_sym(int nn, int pause, float sinank[]);
float ankl_end(float sinank[], int nn);
float calc_lean(int time, float *xtilt, float *ytilt, int *xpos, int *ypos, float *fall);
int main()
{
/*INITIALIZE VARIABLES*/
int TIME = 300;
float STEP;
float HEX;
float HEY;
float SHER;
float SEX;
float SEY;
float FEMUR;
float TIBIA;
float LEG;
float HUMOR;
float ULNA;
float HSTEP;
float BOUNCE;
float SWF;
float SWH;
float SWU;
float SWT;
float FEMFO;
float COSFF;
float SI[810];
int DELAY;
float SIA[541];             /* TYPO: 540 printed; ankl_tbl writes SIA[540] */
float XLEAN;
float YLEAN;
float XINIT;
float YINIT;
float FALFO;                /* TYPO: ':' */
float SINA;
float SINA1;                /* TYPO: ':' */
float SINA2;
float COSA;
float COS2A;
float COSI;
float XHEAD, YHEAD;
float HX, HY;
float X, Y;
float A, Z;
int N;
float XHIPR, YHIPR;
float XHIPL, YHIPL;
float XKNER, YKNER;
float XKNEL, YKNEL;
float XANKR, YANKR;
float XANKL, YANKL;
float XSHOR, YSHOR;
float XSHOL, YSHOL;
float XELBR, YELBR;
float XELBL, YELBL;
float XWRIR, YWRIR;
float XWRIL, YWRIL;
register int i, j, k;
/*FUNCTIONS CALLS*/
hipsNshldrs(&HEX, &HEY, &SHER, &SEX, &SEY, &STEP);
armsNlegs(&FEMUR, &TIBIA, &LEG, &HUMOR, &ULNA);
hstepNbounce(&HSTEP, &BOUNCE, STEP, HEX, HEY, LEG);
SWF = atan(HSTEP/(sqrt((LEG * LEG) - (HSTEP * HSTEP))));
SWH = .24 * (STEP - 4 * SEX) * RAD;
SWU = (1.65 * SWH);
SWT = 25 * RAD + SWF + 5 * HEX * RAD;
swings(&SWF, &SWH, &SWU, &SWT, HSTEP, LEG, STEP, SEX, HEX);
tiltNhip(&FEMFO, &COSFF, STEP, LEG, SWF);
sin_tbl(SI);
DELAY = 10000/(TIME - 50);
ankl_tbl(SIA);
N = 360 + DELAY;
ankl_sym(N, DELAY, SIA);
N = 180 - DELAY;
ankl_end(SIA, N);
calc_lean(TIME, &XLEAN, &YLEAN, &XINIT, &YINIT, &FALFO);
/*SETUP WINDOW*/
prefsize(720, 486);
foreground();
winopen("Synthetic Walker");
doublebuffer();
RGBmode();
gconfig();
RGBcolor(0, 0, 0);
clear();
swapbuffers();
/*BEGIN FINAL SEQUENCE*/
for (j = 1; j < 4; j++) {
for (i = 0; i < 360; i += 9) {
   SINA = SI[i];
   COSA = SI[i + 90];
   COS2A = SI[i * 2 + 90];
   SINA1 = SIA[i];
   SINA2 = SIA[i + 180];
   if (i <= 180)
                           COSI = COSA;
   else
                           COSI = SI[i - 90];
   if ((i >= (180 - DELAY)) && (i <= (180 + DELAY)))
                           FALFO += STEP * .02;
   if ((i >= (360 - DELAY)) || (i <= DELAY))
                           FALFO += STEP * .02;
   X = XINIT - COSI * STEP/2 + FALFO;
   Y = YINIT - BOUNCE * COS2A;
/* Locate Head */
   XHEAD = X + 1.6 * XLEAN + TORSO/15;
   YHEAD = Y + 1.6 * YLEAN;
/* Locate Hips */
  HX = HEX * COSA;
  HY = HEY * SINA - COSFF * COSA;
  XHIPR = X + HX;
  YHIPR = Y + HY;
  XHIPL = X - HX;
  YHIPL = Y - HY;
/* Locate Knees */
  A = SWF * COSA + FEMFO;
  Z = SWF * COSA - FEMFO;
  XKNER = XHIPR + FEMUR * sin((double)(A));
  YKNER = YHIPR - FEMUR * cos((double)(A));
  XKNEL = XHIPL - FEMUR * sin((double)(Z));
  YKNEL = YHIPL - FEMUR * cos((double)(Z));
/* Locate Shoulders */
  HX = SEX * COSA;
  HY = SEY * SINA;
   XSHOR = X + XLEAN - HX;
   YSHOR = Y + YLEAN - HY;
   XSHOL = X + XLEAN + HX;
   YSHOL = Y + YLEAN + HY;
/* Locate Elbows */
   HX = HUMOR * sin((double)(SWH * COSA));
  HY = HUMOR * cos((double)(SWH * COSA));
   XELBR = XSHOR - HX;
   YELBR = YSHOR - HY;
   XELBL = XSHOL + HX;
   YELBL = YSHOL - HY;      /* TYPO: ':' */
/* Locate Ankles */
   A = SWF * COSA + FEMFO - SWT * SINA1;
   Z = -SWF * COSA + FEMFO - SWT * SINA2;
   XANKR = XKNER + TIBIA * sin((double)(A));
   YANKR = YKNER - TIBIA * cos((double)(A));
   XANKL = XKNEL + TIBIA * sin((double)(Z));
   YANKL = YKNEL - TIBIA * cos((double)(Z));
/* Locate Wrists */
  HX = SWH * COSA;         /* TYPO: ':' */
   HY = SWH * (COS2A + 1)/2;
   A = SWU * (COSA - 1)/2;
   Z = SWU * (COSA + 1)/2;
   XWRIR = XELBR - ULNA * sin((double)(HX + A));
   YWRIR = YELBR - ULNA * cos((double)(HY - A));
   XWRIL = XELBL + ULNA * sin((double)(HX + Z));
   YWRIL = YELBL - ULNA * cos((double)(HY + Z));
/* TEST: every joint, in gaitfit's JOINTS order */
printf("F %d %d %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g"
       " %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", j, i,
       XHEAD, YHEAD + YTRANS, XSHOR, YSHOR + YTRANS, XSHOL, YSHOL + YTRANS,
       XELBR, YELBR + YTRANS, XELBL, YELBL + YTRANS, XWRIR, YWRIR + YTRANS,
       XWRIL, YWRIL + YTRANS, XHIPR, YHIPR + YTRANS, XHIPL, YHIPL + YTRANS,
       XKNER, YKNER + YTRANS, XKNEL, YKNEL + YTRANS, XANKR, YANKR + YTRANS,
       XANKL, YANKL + YTRANS);
/*DRAW PORTION*/
/* Joints Seen in Each Frame */
RGBcolor(255, 255, 255);
pnt2(XHEAD, YHEAD + YTRANS);
pnt2(XKNER, YKNER + YTRANS);
pnt2(XANKR, YANKR + YTRANS);
pnt2(XSHOR, YSHOR + YTRANS);
pnt2(XELBR, YELBR + YTRANS);
pnt2(XWRIR, YWRIR + YTRANS);
/* Joints Seen in Many But Not All Frames */
   if ((i <= 110) || (i >= 130))
     pnt2(XANKL, YANKL + YTRANS);
   if (((i <= 67) || (i >= 113)) && ((i <= 247) || (i >= 293)))
     pnt2(XKNEL, YKNEL + YTRANS);
   if (((i <= 48) || (i >= 95)) && ((i <= 265) || (i >= 312)))
    pnt2(XHIPR, YHIPR + YTRANS);
   if (((i <= 88) || (i >= 140)) && ((i <= 220) || (i >= 272)))
     pnt2(XWRIL, YWRIL + YTRANS);
   if (((i <= 30) || (i >= 155)) && ((i <= 215) || (i >= 330)))
     pnt2(XELBL, YELBL + YTRANS);
   if ((i - 180) == 0) {   /* TYPO: braces */
     XINIT += (int)(STEP + FALFO);
     FALFO = 0;
   }
swapbuffers();
RGBcolor(0, 0, 0);
clear();
for (k=0; k<550000; k++);
} /*end of i loop*/
XINIT += (int)(STEP + FALFO);
FALFO = 0.0;
} /*end of j loop*/
return 0;
}                           /*END OF MAIN*/
/*FUNCTIONS*/
float hipsNshldrs(float *hipsx, float *hipsy, float *shldrs, float *shldrsx, float
*shldrsy, float *stride)
{
printf ("\nInput the hip swing value.");
printf ("\nNote: for males the value is typically < 1");
printf ("\n for females the value is typically > 1");
printf ("\nHIP SWING EXCURSION:");
if (scanf ("%f", hipsx) != 1) return 0;
printf ("\n\nInput the shoulder swing value.");
printf ("\nNote: for males the value is typically > 3");
printf ("\n for females the value is typically < 1");
printf ("\nSHOULDER SWING EXCURSION:");
if (scanf ("%f", shldrs) != 1) return 0;
printf ("\n\nInput the length of stride.");
printf ("\nNote: value is typically 40 percent of figure's height");
printf ("\nSTEP SIZE -as a percentage in decimal form:");
if (scanf ("%f", stride) != 1) return 0;
printf ("\n");
*stride = *stride * TORSO * 3.25;
*hipsx = *hipsx * .03 * *stride;
*hipsy = *hipsx/4;
*shldrsx = *shldrs * *hipsx;
*shldrsy = *shldrsx/5;
return 0;
}                            /* end of function: hipsNshldrs */
float armsNlegs(float *uleg, float *lleg, float *leg, float *uarm, float *larm)
{
*uleg = (.77 * TORSO);
*lleg = (.77 * TORSO);
*leg = *uleg + *lleg + (.3 * TORSO);
*uarm = (.59 * TORSO);
*larm = (.56 * TORSO);
return 0;
}                            /* end of function: armsNlegs */
float hstepNbounce(float *hstep, float *boing, float stride, float hipsx, float hipsy,
float leg)
{
*hstep = stride/2 - hipsx;
*boing = (leg - sqrt((double) ((leg * leg) - (*hstep * *hstep))) - hipsy)/2;
return 0;
}                            /* end of function: hstepNbounce */
float swings(float *swfem, float *swhum, float *swuln, float *swtib, float hstep,
float leg, float stride, float shldrsx, float hipsx)
{
*swfem = atan(hstep/sqrt((double) ((leg * leg) - (hstep * hstep))));
*swtib = 25 * RAD + *swfem + 5 * hipsx * RAD;
*swhum = .24 * (stride - (4 * shldrsx)) * RAD;
*swuln = (1.65 * *swhum);
return 0;
}                            /* end of function: swings */
float tiltNhip(float *femtilt, float *hipcorr, float stride, float leg, float swfem)
{
*femtilt = RAD * 0.4 * stride;
*hipcorr = leg * (cos((double) (swfem - *femtilt)) - cos((double) (swfem +
*femtilt)));
return 0;
}                             /* end of function: tiltNhip */
float sin_tbl(float sinval[])
{
int i;
for (i = 0; i < 810; i++)
   sinval[i] = sin((double)(i * RAD));
return 0;
}                             /* end of function: sin_tbl */
float ankl_tbl(float sinank[])
{
int i;
for (i = 0; i < 181; i++) {
   sinank[i] = 0;
   sinank[i + 360] = 0;
}
return 0;
}                             /* end of function: ankl_tbl */
float ankl_sym(int nn, int pause, float sinank[])
{
int I, j, Z;
float A;
I = 0;
for (j = 270; j < (nn + 1); j++) {
  Z = I;
  A = (2 * Z - 2 * pause * Z/(90 + pause)) * RAD;
  A = (cos((double)(A)) + 1)/2;
   sinank[j] = A;
   sinank[j - 2 * I] = A;
  I = I + 1;
}
for (I = 360; I < (nn + 1); I++)
   sinank[I - 360] = sinank[I];
return 0;
}                            /* end of function: ankl_sym */
float ankl_end(float sinank[], int nn)
{
int i;
for (i = nn; i < 181; i++)
   sinank[i + 360] = sinank[i];
return 0;
}                            /* end of function: ankl_end */
float calc_lean(int time, float *xtilt, float *ytilt, int *xpos, int *ypos, float *fall)
{
float A;
A = RAD * 300/(time - 140);
*xtilt = TORSO * sin((double)(A));
*ytilt = TORSO * cos((double)(A));
*xpos = 130;
*ypos = 550;
*fall = 0;
return 0;
}                            /* end of function: calc_lean */
/*END PROGRAM*/
