<?xml version="1.0" encoding="utf-8"?>
<MRML>
  <VolumeProperty name="CT-Bone" specularPower="10" scalarOpacity="8 -3024 0 -16.4458 0 641.385 0.715686 3071 0.705882"
    specular="0.2" shade="1" ambient="0.1" diffuse="0.9" interpolation="1"
    colorTransfer="16 -3024 0 0 0 -16.4458 0.729412 0.254902 0.301961 641.385 0.905882 0.815686 0.552941 3071 1 1 1"/>
</MRML>
