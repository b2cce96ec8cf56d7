// The table of `equal_to_fdlibm_as_java_strictmath` (src/model/trig.rs): for each
// (function, argument bits) line on stdin, Java's StrictMath result — fdlibm's, bit for
// bit, by the StrictMath specification — printed as the test's Rust row.
//
//   javac -d /tmp tests/data/scripts/StrictMathTable.java
//   java -cp /tmp StrictMathTable < ARGS        (ARGS: lines "sin 0xc04e000000000000")
//
// The shipped table was printed by OpenJDK 17; any conforming JDK gives the same bits.
import java.io.BufferedReader;
import java.io.InputStreamReader;

public class StrictMathTable {
    public static void main(String[] args) throws Exception {
        BufferedReader in = new BufferedReader(new InputStreamReader(System.in));
        System.out.println("// " + System.getProperty("java.vm.name") + " " + System.getProperty("java.version"));
        for (String line; (line = in.readLine()) != null; ) {
            line = line.trim();
            if (line.isEmpty() || line.startsWith("#")) continue;
            String[] p = line.split("\\s+");
            String hex = p[1].startsWith("0x") ? p[1].substring(2) : p[1];
            double x = Double.longBitsToDouble(Long.parseUnsignedLong(hex, 16));
            double y;
            switch (p[0]) {
                case "sin": y = StrictMath.sin(x); break;
                case "cos": y = StrictMath.cos(x); break;
                case "exp": y = StrictMath.exp(x); break;
                case "ln": y = StrictMath.log(x); break;
                case "asin": y = StrictMath.asin(x); break;
                default: throw new IllegalArgumentException(p[0]);
            }
            System.out.printf("(\"%s\", 0x%016x, 0x%016x),%n", p[0],
                Double.doubleToRawLongBits(x), Double.doubleToRawLongBits(y));
        }
    }
}
