<?xml version="1.0" encoding="iso-8859-1"?>
<!-- The bouncing ball of the SpaceEx examples (Frehse et al., "SpaceEx: Scalable Verification
     of Hybrid Systems", CAV 2011), with its constants bound in a network, and a timer that
     synchronises with every bounce on the label "hop" and counts it. Written for this test
     from the published definition. -->
<sspaceex xmlns="http://www-verimag.imag.fr/xml-namespaces/sspaceex" version="0.2" math="SpaceEx">
  <component id="ball">
    <param name="x" type="real" local="false" d1="1" d2="1" dynamics="any" />
    <param name="v" type="real" local="false" d1="1" d2="1" dynamics="any" />
    <param name="g" type="real" local="false" d1="1" d2="1" dynamics="const" />
    <param name="c" type="real" local="false" d1="1" d2="1" dynamics="const" />
    <param name="hop" type="label" local="false" />
    <location id="1" name="always">
      <invariant>x &gt;= 0</invariant>
      <flow>x' == v &amp; v' == -g</flow>
    </location>
    <transition source="1" target="1">
      <label>hop</label>
      <guard>x &lt;= 0 &amp; v &lt; 0</guard>
      <assignment>v' := -c*v</assignment>
    </transition>
  </component>
  <component id="counter">
    <param name="n" type="real" local="false" d1="1" d2="1" dynamics="any" />
    <param name="tick" type="label" local="false" />
    <location id="1" name="count">
      <flow>n' == 0</flow>
    </location>
    <transition source="1" target="1">
      <label>tick</label>
      <assignment>n' := n + 1</assignment>
    </transition>
  </component>
  <component id="system">
    <param name="pos" type="real" local="false" d1="1" d2="1" dynamics="any" controlled="true" />
    <param name="vel" type="real" local="false" d1="1" d2="1" dynamics="any" controlled="true" />
    <param name="bounces" type="real" local="false" d1="1" d2="1" dynamics="any" controlled="true" />
    <param name="hop" type="label" local="false" />
    <bind component="ball" as="ball_1">
      <map key="x">pos</map>
      <map key="v">vel</map>
      <map key="g">9.81</map>
      <map key="c">0.75</map>
      <map key="hop">hop</map>
    </bind>
    <bind component="counter" as="counter_1">
      <map key="n">bounces</map>
      <map key="tick">hop</map>
    </bind>
  </component>
</sspaceex>
