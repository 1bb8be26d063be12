// Straight-line SH basis and per-coefficient loops for the PRT shaders, any order up to 10 chosen by the
// specialization constant ORDER (which the including shader declares): the recurrence of sh.h sh_eval_f written out
// for every (l, m) with constant indices, each guarded by ORDER > l, so that after specialization only the needed
// terms remain and every array is indexed by constants. lavapipe then keeps them in registers; the loop form of the
// same recurrence, with dynamically indexed arrays, ran 3 to 6 times slower there (docs/prt.md "Bake speed").
// The constants are the float tables of sh_recurrence_table (PRT_SH_* offsets in shared.h), read with constant
// indices. Include only, after declaring ORDER and a `readonly buffer { float sh_c[]; }`.
#ifndef PRT_SH_GLSL
#define PRT_SH_GLSL

// F(k) for k = 0 .. 99; F tests k < ORDER * ORDER itself where it matters.
#define PRT_FOR_K(F) \
    F(0) F(1) F(2) F(3) F(4) F(5) F(6) F(7) F(8) F(9) \
    F(10) F(11) F(12) F(13) F(14) F(15) F(16) F(17) F(18) F(19) \
    F(20) F(21) F(22) F(23) F(24) F(25) F(26) F(27) F(28) F(29) \
    F(30) F(31) F(32) F(33) F(34) F(35) F(36) F(37) F(38) F(39) \
    F(40) F(41) F(42) F(43) F(44) F(45) F(46) F(47) F(48) F(49) \
    F(50) F(51) F(52) F(53) F(54) F(55) F(56) F(57) F(58) F(59) \
    F(60) F(61) F(62) F(63) F(64) F(65) F(66) F(67) F(68) F(69) \
    F(70) F(71) F(72) F(73) F(74) F(75) F(76) F(77) F(78) F(79) \
    F(80) F(81) F(82) F(83) F(84) F(85) F(86) F(87) F(88) F(89) \
    F(90) F(91) F(92) F(93) F(94) F(95) F(96) F(97) F(98) F(99)

// F(e) for e = 0 .. 299 (transport elements: L^2 coefficients times up to 3 channels).
#define PRT_FOR_E(F) \
    F(0) F(1) F(2) F(3) F(4) F(5) F(6) F(7) F(8) F(9) \
    F(10) F(11) F(12) F(13) F(14) F(15) F(16) F(17) F(18) F(19) \
    F(20) F(21) F(22) F(23) F(24) F(25) F(26) F(27) F(28) F(29) \
    F(30) F(31) F(32) F(33) F(34) F(35) F(36) F(37) F(38) F(39) \
    F(40) F(41) F(42) F(43) F(44) F(45) F(46) F(47) F(48) F(49) \
    F(50) F(51) F(52) F(53) F(54) F(55) F(56) F(57) F(58) F(59) \
    F(60) F(61) F(62) F(63) F(64) F(65) F(66) F(67) F(68) F(69) \
    F(70) F(71) F(72) F(73) F(74) F(75) F(76) F(77) F(78) F(79) \
    F(80) F(81) F(82) F(83) F(84) F(85) F(86) F(87) F(88) F(89) \
    F(90) F(91) F(92) F(93) F(94) F(95) F(96) F(97) F(98) F(99) \
    F(100) F(101) F(102) F(103) F(104) F(105) F(106) F(107) F(108) F(109) \
    F(110) F(111) F(112) F(113) F(114) F(115) F(116) F(117) F(118) F(119) \
    F(120) F(121) F(122) F(123) F(124) F(125) F(126) F(127) F(128) F(129) \
    F(130) F(131) F(132) F(133) F(134) F(135) F(136) F(137) F(138) F(139) \
    F(140) F(141) F(142) F(143) F(144) F(145) F(146) F(147) F(148) F(149) \
    F(150) F(151) F(152) F(153) F(154) F(155) F(156) F(157) F(158) F(159) \
    F(160) F(161) F(162) F(163) F(164) F(165) F(166) F(167) F(168) F(169) \
    F(170) F(171) F(172) F(173) F(174) F(175) F(176) F(177) F(178) F(179) \
    F(180) F(181) F(182) F(183) F(184) F(185) F(186) F(187) F(188) F(189) \
    F(190) F(191) F(192) F(193) F(194) F(195) F(196) F(197) F(198) F(199) \
    F(200) F(201) F(202) F(203) F(204) F(205) F(206) F(207) F(208) F(209) \
    F(210) F(211) F(212) F(213) F(214) F(215) F(216) F(217) F(218) F(219) \
    F(220) F(221) F(222) F(223) F(224) F(225) F(226) F(227) F(228) F(229) \
    F(230) F(231) F(232) F(233) F(234) F(235) F(236) F(237) F(238) F(239) \
    F(240) F(241) F(242) F(243) F(244) F(245) F(246) F(247) F(248) F(249) \
    F(250) F(251) F(252) F(253) F(254) F(255) F(256) F(257) F(258) F(259) \
    F(260) F(261) F(262) F(263) F(264) F(265) F(266) F(267) F(268) F(269) \
    F(270) F(271) F(272) F(273) F(274) F(275) F(276) F(277) F(278) F(279) \
    F(280) F(281) F(282) F(283) F(284) F(285) F(286) F(287) F(288) F(289) \
    F(290) F(291) F(292) F(293) F(294) F(295) F(296) F(297) F(298) F(299)

// Y_l,+-m from P = N_l^m(z) and (c, s) = (C_m, S_m) (sh.h: Y_lm = N C_m, Y_l,-m = N S_m, Y_l0 = N).
#define PRT_PUT(l, m, p)                                                                                          \
    if ((m) == 0) {                                                                                               \
        prt_y[(l) * ((l) + 1)] = (p);                                                                             \
    } else {                                                                                                      \
        prt_y[(l) * ((l) + 1) + (m)] = (p) * c;                                                                   \
        prt_y[(l) * ((l) + 1) - (m)] = (p) * s;                                                                   \
    }
// One step up the column: N_l^m = a_lm (z N_{l-1}^m - b_lm N_{l-2}^m).
#define PRT_STEP(l, m)                                                                                            \
    if (ORDER > (l)) {                                                                                            \
        float p = sh_c[PRT_SH_A + 10u * (l) + (m)] * (d.z * p1 - sh_c[PRT_SH_B + 10u * (l) + (m)] * p2);          \
        p2 = p1;                                                                                                  \
        p1 = p;                                                                                                   \
        PRT_PUT(l, m, p)                                                                                          \
    }
#define PRT_COL0                                                                                          \
    if (ORDER > 0u) {                                                                                 \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 0u];                                                   \
        PRT_PUT(0, 0, p1)                                                                             \
        PRT_STEP(1, 0) PRT_STEP(2, 0) PRT_STEP(3, 0) PRT_STEP(4, 0)                                   \
        PRT_STEP(5, 0) PRT_STEP(6, 0) PRT_STEP(7, 0) PRT_STEP(8, 0)                                   \
        PRT_STEP(9, 0)                                                                                \
    }
#define PRT_COL1                                                                                          \
    if (ORDER > 1u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 1u];                                                   \
        PRT_PUT(1, 1, p1)                                                                             \
        PRT_STEP(2, 1) PRT_STEP(3, 1) PRT_STEP(4, 1) PRT_STEP(5, 1)                                   \
        PRT_STEP(6, 1) PRT_STEP(7, 1) PRT_STEP(8, 1) PRT_STEP(9, 1)                                   \
    }
#define PRT_COL2                                                                                          \
    if (ORDER > 2u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 2u];                                                   \
        PRT_PUT(2, 2, p1)                                                                             \
        PRT_STEP(3, 2) PRT_STEP(4, 2) PRT_STEP(5, 2) PRT_STEP(6, 2)                                   \
        PRT_STEP(7, 2) PRT_STEP(8, 2) PRT_STEP(9, 2)                                                  \
    }
#define PRT_COL3                                                                                          \
    if (ORDER > 3u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 3u];                                                   \
        PRT_PUT(3, 3, p1)                                                                             \
        PRT_STEP(4, 3) PRT_STEP(5, 3) PRT_STEP(6, 3) PRT_STEP(7, 3)                                   \
        PRT_STEP(8, 3) PRT_STEP(9, 3)                                                                 \
    }
#define PRT_COL4                                                                                          \
    if (ORDER > 4u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 4u];                                                   \
        PRT_PUT(4, 4, p1)                                                                             \
        PRT_STEP(5, 4) PRT_STEP(6, 4) PRT_STEP(7, 4) PRT_STEP(8, 4)                                   \
        PRT_STEP(9, 4)                                                                                \
    }
#define PRT_COL5                                                                                          \
    if (ORDER > 5u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 5u];                                                   \
        PRT_PUT(5, 5, p1)                                                                             \
        PRT_STEP(6, 5) PRT_STEP(7, 5) PRT_STEP(8, 5) PRT_STEP(9, 5)                                   \
    }
#define PRT_COL6                                                                                          \
    if (ORDER > 6u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 6u];                                                   \
        PRT_PUT(6, 6, p1)                                                                             \
        PRT_STEP(7, 6) PRT_STEP(8, 6) PRT_STEP(9, 6)                                                  \
    }
#define PRT_COL7                                                                                          \
    if (ORDER > 7u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 7u];                                                   \
        PRT_PUT(7, 7, p1)                                                                             \
        PRT_STEP(8, 7) PRT_STEP(9, 7)                                                                 \
    }
#define PRT_COL8                                                                                          \
    if (ORDER > 8u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 8u];                                                   \
        PRT_PUT(8, 8, p1)                                                                             \
        PRT_STEP(9, 8)                                                                                \
    }
#define PRT_COL9                                                                                          \
    if (ORDER > 9u) {                                                                                 \
        float cn = d.x * c - d.y * s;                                                                 \
        s = d.x * s + d.y * c;                                                                        \
        c = cn;                                                                                       \
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + 9u];                                                   \
        PRT_PUT(9, 9, p1)                                                                             \
    }

// All L^2 basis values at the unit direction d into prt_y (prt_y[k], k = l(l+1)+m, constant indices).
float prt_y[100];
void prt_sh_eval(vec3 d)
{
    float c = 1.0, s = 0.0;
    PRT_COL0
    PRT_COL1
    PRT_COL2
    PRT_COL3
    PRT_COL4
    PRT_COL5
    PRT_COL6
    PRT_COL7
    PRT_COL8
    PRT_COL9
}

#endif
