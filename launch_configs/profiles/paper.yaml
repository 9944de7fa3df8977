# EOTS disturbance profile: band powers of the drone body angular rate (paper §2.2).
# Each row: selected_hz = upper band edge; representative_hz and bandwidth_hz by Eq. 1;
# averaged_power = band integral of the PSD / bandwidth, (rad/s)^2/Hz;
# amplitude_peak_rad_s = sqrt(averaged_power * bandwidth_hz) * sqrt(2) (Eq. 2).
format: eots-disturbance-profile/1
description: 'Paper profile: Table 1 band powers (printed rows as printed, elided rows filled by log-log interpolation; the completed table carries 0.1255 rad/s RMS), scaled per axis to the raw RMS of Table 2 (roll 0.0841, pitch 0.126, yaw 0.0559 rad/s). Regenerate with `eots paper-profile`.'
created_by: eots-core 0.1.0 paper::paper_profile
units:
  frequency: Hz
  averaged_power: (rad/s)^2/Hz
  amplitude_peak: rad/s
  rms: rad/s
options:
  bands:
    fmax_hz: 100.0
    fmin_hz: 0.1
    ratio: 0.75
    rounding: paper
  psd:
    window: boxcar
    segment_s: null
    overlap: 0.5
    detrend: none
  mean: keep
combine: mean
sources: []
axes:
  roll:
    raw_rms_rad_s: 0.0841
    bands:
      - {selected_hz:   0.1, representative_hz:               0.05, bandwidth_hz:                 0.1, averaged_power:  1.413186261124612e-4, amplitude_peak_rad_s:  0.005316363909900473}
      - {selected_hz:  0.13, representative_hz:              0.115, bandwidth_hz:                0.03, averaged_power: 3.5430486812067864e-4, amplitude_peak_rad_s:  0.004610671544063914}
      - {selected_hz:  0.18, representative_hz:              0.155, bandwidth_hz: 0.04999999999999999, averaged_power: 1.8520763345909624e-4, amplitude_peak_rad_s:  0.004303575646588499}
      - {selected_hz:  0.24, representative_hz:               0.21, bandwidth_hz:                0.06, averaged_power:  8.230143981808889e-4, amplitude_peak_rad_s:  0.009937893528394571}
      - {selected_hz:  0.32, representative_hz:               0.28, bandwidth_hz: 0.08000000000000002, averaged_power:  7.849119572896783e-4, amplitude_peak_rad_s:  0.011206512087458282}
      - {selected_hz:  0.42, representative_hz:               0.37, bandwidth_hz: 0.09999999999999998, averaged_power:  7.496805681516949e-4, amplitude_peak_rad_s:  0.012244840286028192}
      - {selected_hz:  0.56, representative_hz:               0.49, bandwidth_hz: 0.14000000000000007, averaged_power:  7.157723529689588e-4, amplitude_peak_rad_s:  0.014156844946219781}
      - {selected_hz:  0.75, representative_hz:              0.655, bandwidth_hz: 0.18999999999999995, averaged_power:   6.82348299352613e-4, amplitude_peak_rad_s:  0.016102557366890292}
      - {selected_hz:     1, representative_hz:              0.875, bandwidth_hz:                0.25, averaged_power:  6.505537597464989e-4, amplitude_peak_rad_s:  0.018035434008452624}
      - {selected_hz:  1.34, representative_hz:               1.17, bandwidth_hz:  0.3400000000000001, averaged_power: 2.9634165444705724e-4, amplitude_peak_rad_s:  0.014195503690394328}
      - {selected_hz:  1.78, representative_hz:               1.56, bandwidth_hz: 0.43999999999999995, averaged_power:  1.360365671755428e-4, amplitude_peak_rad_s:  0.010941306097284623}
      - {selected_hz:  2.38, representative_hz:               2.08, bandwidth_hz:  0.5999999999999999, averaged_power:  6.244801340343516e-5, amplitude_peak_rad_s:  0.008656651551502012}
      - {selected_hz:  3.17, representative_hz:              2.775, bandwidth_hz:                0.79, averaged_power: 2.8620383014943194e-5, amplitude_peak_rad_s:  0.006724597026113182}
      - {selected_hz:  4.22, representative_hz:              3.695, bandwidth_hz:  1.0499999999999998, averaged_power:  1.318644828836482e-5, amplitude_peak_rad_s:   0.00526227530689588}
      - {selected_hz:  5.63, representative_hz:              4.925, bandwidth_hz:  1.4100000000000001, averaged_power: 6.0588261746002065e-6, amplitude_peak_rad_s:  0.004133508172530035}
      - {selected_hz:  7.51, representative_hz:               6.57, bandwidth_hz:                1.88, averaged_power: 2.7775057420222037e-6, amplitude_peak_rad_s: 0.0032316283186659147}
      - {selected_hz: 10.01, representative_hz:               8.76, bandwidth_hz:                 2.5, averaged_power:  1.275022734013124e-6, amplitude_peak_rad_s: 0.0025248987445174154}
      - {selected_hz: 13.35, representative_hz:              11.68, bandwidth_hz:                3.34, averaged_power: 1.5070176843166193e-6, amplitude_peak_rad_s:   0.00317283440022246}
      - {selected_hz:  17.8, representative_hz:             15.575, bandwidth_hz:   4.450000000000001, averaged_power: 2.6871584926246064e-6, amplitude_peak_rad_s:  0.004890369166469849}
      - {selected_hz: 23.73, representative_hz:             20.765, bandwidth_hz:                5.93, averaged_power: 6.7822507338081755e-6, amplitude_peak_rad_s:  0.008968695206269693}
      - {selected_hz: 31.64, representative_hz: 27.685000000000002, bandwidth_hz:                7.91, averaged_power: 6.7526660690153264e-6, amplitude_peak_rad_s:  0.010335723352132762}
      - {selected_hz: 42.19, representative_hz:             36.915, bandwidth_hz:  10.549999999999997, averaged_power: 1.2955075330191587e-5, amplitude_peak_rad_s:  0.016533362920683817}
      - {selected_hz: 56.25, representative_hz:              49.22, bandwidth_hz:  14.060000000000002, averaged_power:  2.335280554668877e-4, amplitude_peak_rad_s:   0.08103584959589727}
      - {selected_hz:    75, representative_hz:             65.625, bandwidth_hz:               18.75, averaged_power:  4.602323339254097e-6, amplitude_peak_rad_s:  0.013137241918379545}
      - {selected_hz:   100, representative_hz:               87.5, bandwidth_hz:                  25, averaged_power: 1.0362668572789722e-4, amplitude_peak_rad_s:   0.07198148571955751}
  pitch:
    raw_rms_rad_s: 0.126
    bands:
      - {selected_hz:   0.1, representative_hz:               0.05, bandwidth_hz:                 0.1, averaged_power:  3.172111944420159e-4, amplitude_peak_rad_s:  0.007965063646224253}
      - {selected_hz:  0.13, representative_hz:              0.115, bandwidth_hz:                0.03, averaged_power:  7.952912755020841e-4, amplitude_peak_rad_s:  0.006907783763995877}
      - {selected_hz:  0.18, representative_hz:              0.155, bandwidth_hz: 0.04999999999999999, averaged_power: 4.1572676048085727e-4, amplitude_peak_rad_s:  0.006447687651250309}
      - {selected_hz:  0.24, representative_hz:               0.21, bandwidth_hz:                0.06, averaged_power:  0.001847381250948321, amplitude_peak_rad_s:  0.014889115155501974}
      - {selected_hz:  0.32, representative_hz:               0.28, bandwidth_hz: 0.08000000000000002, averaged_power: 0.0017618545152394782, amplitude_peak_rad_s:  0.016789780297499925}
      - {selected_hz:  0.42, representative_hz:               0.37, bandwidth_hz: 0.09999999999999998, averaged_power:  0.001682772292762892, amplitude_peak_rad_s:  0.018345420642563046}
      - {selected_hz:  0.56, representative_hz:               0.49, bandwidth_hz: 0.14000000000000007, averaged_power:  0.001606660135891561, amplitude_peak_rad_s:  0.021210017398617036}
      - {selected_hz:  0.75, representative_hz:              0.655, bandwidth_hz: 0.18999999999999995, averaged_power: 0.0015316347534462377, amplitude_peak_rad_s:  0.024125115674532426}
      - {selected_hz:     1, representative_hz:              0.875, bandwidth_hz:                0.25, averaged_power: 0.0014602670635483518, amplitude_peak_rad_s:   0.02702098317556517}
      - {selected_hz:  1.34, representative_hz:               1.17, bandwidth_hz:  0.3400000000000001, averaged_power:  6.651840083363587e-4, amplitude_peak_rad_s:  0.021267936563492098}
      - {selected_hz:  1.78, representative_hz:               1.56, bandwidth_hz: 0.43999999999999995, averaged_power:  3.053548081284409e-4, amplitude_peak_rad_s:   0.01639244433124688}
      - {selected_hz:  2.38, representative_hz:               2.08, bandwidth_hz:  0.5999999999999999, averaged_power:  1.401740836800277e-4, amplitude_peak_rad_s:  0.012969537401774716}
      - {selected_hz:  3.17, representative_hz:              2.775, bandwidth_hz:                0.79, averaged_power:  6.424281166116978e-5, amplitude_peak_rad_s:  0.010074901608683247}
      - {selected_hz:  4.22, representative_hz:              3.695, bandwidth_hz:  1.0499999999999998, averaged_power:  2.959899290749786e-5, amplitude_peak_rad_s:  0.007884027213660891}
      - {selected_hz:  5.63, representative_hz:              4.925, bandwidth_hz:  1.4100000000000001, averaged_power:   1.35999587643317e-5, amplitude_peak_rad_s:  0.006192889770972466}
      - {selected_hz:  7.51, representative_hz:               6.57, bandwidth_hz:                1.88, averaged_power:  6.234534952917513e-6, amplitude_peak_rad_s:  0.004841678574933475}
      - {selected_hz: 10.01, representative_hz:               8.76, bandwidth_hz:                 2.5, averaged_power: 2.8619828505491257e-6, amplitude_peak_rad_s:  0.003782844730192561}
      - {selected_hz: 13.35, representative_hz:              11.68, bandwidth_hz:                3.34, averaged_power:     3.382730874463e-6, amplitude_peak_rad_s: 0.0047535925615699165}
      - {selected_hz:  17.8, representative_hz:             15.575, bandwidth_hz:   4.450000000000001, averaged_power:  6.031736781973255e-6, amplitude_peak_rad_s: 0.0073268313314530445}
      - {selected_hz: 23.73, representative_hz:             20.765, bandwidth_hz:                5.93, averaged_power:  1.522379544338652e-5, amplitude_peak_rad_s:  0.013437046325683488}
      - {selected_hz: 31.64, representative_hz: 27.685000000000002, bandwidth_hz:                7.91, averaged_power: 1.5157388154310288e-5, amplitude_peak_rad_s:  0.015485150325430774}
      - {selected_hz: 42.19, representative_hz:             36.915, bandwidth_hz:  10.549999999999997, averaged_power: 2.9079641039717125e-5, amplitude_peak_rad_s:  0.024770555624330094}
      - {selected_hz: 56.25, representative_hz:              49.22, bandwidth_hz:  14.060000000000002, averaged_power:  5.241893121110718e-4, amplitude_peak_rad_s:   0.12140923958481636}
      - {selected_hz:    75, representative_hz:             65.625, bandwidth_hz:               18.75, averaged_power: 1.0330616167265635e-5, amplitude_peak_rad_s:  0.019682431411603123}
      - {selected_hz:   100, representative_hz:               87.5, bandwidth_hz:                  25, averaged_power:  2.326058896840289e-4, amplitude_peak_rad_s:   0.10784384305189355}
  yaw:
    raw_rms_rad_s: 0.0559
    bands:
      - {selected_hz:   0.1, representative_hz:               0.05, bandwidth_hz:                 0.1, averaged_power:  6.243541902899696e-5, amplitude_peak_rad_s: 0.0035337068081264743}
      - {selected_hz:  0.13, representative_hz:              0.115, bandwidth_hz:                0.03, averaged_power: 1.5653402183180067e-4, amplitude_peak_rad_s:  0.003064643749264838}
      - {selected_hz:  0.18, representative_hz:              0.155, bandwidth_hz: 0.04999999999999999, averaged_power:  8.182584646121112e-5, amplitude_peak_rad_s: 0.0028605217436896216}
      - {selected_hz:  0.24, representative_hz:               0.21, bandwidth_hz:                0.06, averaged_power:  3.636127114371267e-4, amplitude_peak_rad_s: 0.0066055677554965105}
      - {selected_hz:  0.32, representative_hz:               0.28, bandwidth_hz: 0.08000000000000002, averaged_power: 3.4677882387033725e-4, amplitude_peak_rad_s:  0.007448799354208299}
      - {selected_hz:  0.42, representative_hz:               0.37, bandwidth_hz: 0.09999999999999998, averaged_power: 3.3121338423711344e-4, amplitude_peak_rad_s:  0.008138960427930749}
      - {selected_hz:  0.56, representative_hz:               0.49, bandwidth_hz: 0.14000000000000007, averaged_power: 3.1623253081603105e-4, amplitude_peak_rad_s:  0.009409841052243588}
      - {selected_hz:  0.75, representative_hz:              0.655, bandwidth_hz: 0.18999999999999995, averaged_power: 3.0146558288714654e-4, amplitude_peak_rad_s:  0.010703126715923513}
      - {selected_hz:     1, representative_hz:              0.875, bandwidth_hz:                0.25, averaged_power:  2.874185640492898e-4, amplitude_peak_rad_s:   0.01198788063106423}
      - {selected_hz:  1.34, representative_hz:               1.17, bandwidth_hz:  0.3400000000000001, averaged_power: 1.3092552538986754e-4, amplitude_peak_rad_s:  0.009435536935708002}
      - {selected_hz:  1.78, representative_hz:               1.56, bandwidth_hz: 0.43999999999999995, averaged_power:  6.010177361979298e-5, amplitude_peak_rad_s:  0.007272520937434132}
      - {selected_hz:  2.38, representative_hz:               2.08, bandwidth_hz:  0.5999999999999999, averaged_power:  2.758990793803146e-5, amplitude_peak_rad_s:  0.005753945561581005}
      - {selected_hz:  3.17, representative_hz:              2.775, bandwidth_hz:                0.79, averaged_power: 1.2644657363752831e-5, amplitude_peak_rad_s:   0.00446973809464598}
      - {selected_hz:  4.22, representative_hz:              3.695, bandwidth_hz:  1.0499999999999998, averaged_power:  5.825852168510859e-6, amplitude_peak_rad_s:  0.003497754930505109}
      - {selected_hz:  5.63, representative_hz:              4.925, bandwidth_hz:  1.4100000000000001, averaged_power: 2.6768258469621658e-6, amplitude_peak_rad_s: 0.0027474804618838164}
      - {selected_hz:  7.51, representative_hz:               6.57, bandwidth_hz:                1.88, averaged_power: 1.2271187431485372e-6, amplitude_peak_rad_s:   0.00214801454237128}
      - {selected_hz: 10.01, representative_hz:               8.76, bandwidth_hz:                 2.5, averaged_power:  5.633127129770984e-7, amplitude_peak_rad_s:  0.001678262066807652}
      - {selected_hz: 13.35, representative_hz:              11.68, bandwidth_hz:                3.34, averaged_power:  6.658094774395772e-7, amplitude_peak_rad_s:  0.002108935112633003}
      - {selected_hz:  17.8, representative_hz:             15.575, bandwidth_hz:   4.450000000000001, averaged_power:  1.187202784938136e-6, amplitude_peak_rad_s: 0.0032505545351446444}
      - {selected_hz: 23.73, representative_hz:             20.765, bandwidth_hz:                5.93, averaged_power: 2.9964391685215817e-6, amplitude_peak_rad_s:  0.005961356266711961}
      - {selected_hz: 31.64, representative_hz: 27.685000000000002, bandwidth_hz:                7.91, averaged_power:  2.983368485668325e-6, amplitude_peak_rad_s:  0.006869999231679209}
      - {selected_hz: 42.19, representative_hz:             36.915, bandwidth_hz:  10.549999999999997, averaged_power:  5.723630203912728e-6, amplitude_peak_rad_s:  0.010989476661905178}
      - {selected_hz: 56.25, representative_hz:              49.22, bandwidth_hz:  14.060000000000002, averaged_power: 1.0317409954508681e-4, amplitude_peak_rad_s:   0.05386330549834314}
      - {selected_hz:    75, representative_hz:             65.625, bandwidth_hz:               18.75, averaged_power:  2.033334133637776e-6, amplitude_peak_rad_s:  0.008732126316735037}
      - {selected_hz:   100, representative_hz:               87.5, bandwidth_hz:                  25, averaged_power: 4.5782893055149305e-5, amplitude_peak_rad_s:    0.0478450065603242}
